"""What a march's records say: when max A crossed a level, the blow-up's exponent, an
oscillation, an exponential focusing (the history rows of :class:`.outcome.Watch`:
t, max A, R of the max, settling rate)."""

import numpy as np

#: a march settles outside R_CORE (droplet radii): the centre of a singular state concentrates for
#: ever, and no value there is one the model has (a steady answer is compared outside it too)
R_CORE = 0.02
#: a collapse's growth: t_growth is when max A first reaches GROWTH times its start (1)
GROWTH = 100.0
#: focusing: max A above FOCUS_A, growing at a rate constant within FOCUS_TOL (relative: the cells'
#: births make it jitter by a few 1e-3) over the last FOCUS_ROWS samples, at a place fixed within
#: FOCUS_AT (droplet radii)
FOCUS_A, FOCUS_TOL, FOCUS_ROWS, FOCUS_AT = 1e5, 2e-2, 10, 1e-3


def crossing(growth, level) -> tuple[float | None, float | None]:
    """(t, spread): the first time the smallest 1 / A reaches ``level``, the root of the
    parabola through the three records around the crossing (u is smooth in t; linear where
    fewer exist), and its distance from the linear one (a bound of its own error); None."""
    g = np.asarray(growth, dtype=float).reshape(-1, 3)[:, :2]
    below = np.flatnonzero(g[:, 1] <= level)
    if len(below) == 0:
        return None, None
    i = int(below[0])
    if i == 0:
        return float(g[0, 0]), 0.0
    (t0, u0), (t1, u1) = g[i - 1], g[i]
    linear = float(t0 + (u0 - level) / (u0 - u1) * (t1 - t0))
    if i < 2:
        return linear, abs(t1 - t0)
    t, u = g[i - 2:i + 1, 0], g[i - 2:i + 1, 1]
    c2, c1, c0 = np.polyfit(t - t1, u - level, 2)
    roots = np.roots([c2, c1, c0]) if abs(c2) > 1e-300 else np.array([-c0 / c1])
    real = [float(r.real) + t1 for r in roots if abs(r.imag) < 1e-12 and t0 - 1e-12 <= r.real + t1 <= t1 + 1e-12]
    best = min(real, key=lambda r: abs(r - linear)) if real else linear
    return best, abs(best - linear)  # the crossing, and how far the linear one is from it


def blow_up_facts(march: dict) -> dict:
    """t_growth (max A reaches GROWTH) and the local exponent gamma of A ~ (T* - t)^-gamma
    between max A = 1e2 and 1e5, from the march's record of the smallest 1 / A."""
    s, t_star = march["state"], march["blow_up_time"]
    t_growth, spread = crossing(s.growth, 1.0 / GROWTH)
    t2, t5 = crossing(s.growth, 1e-2)[0], crossing(s.growth, 1e-5)[0]
    exponent = None
    if t2 is not None and t5 is not None and t_star - t5 > 0:
        exponent = float(np.log(1e3) / np.log((t_star - t2) / (t_star - t5)))
    return {"t_growth": t_growth, "t_growth_spread": spread, "exponent": exponent}


def oscillation_of(h) -> dict[str, float] | None:
    """{'period', 'amplitude', 'cycles'} when max A (history rows) keeps oscillating
    regularly over the second half of the march, else None."""
    if len(h) < 20:
        return None
    t, top = h[:, 0], h[:, 1]
    half = t >= 0.5 * t[-1]
    idx = [i for i in np.flatnonzero(half)[1:-1] if top[i] > top[i - 1] and top[i] >= top[i + 1]]
    if len(idx) < 4:
        return None
    spacing = np.diff(t[idx])
    swing = float(np.ptp(top[half]) / np.mean(top[half]))
    if np.std(spacing) > 0.25 * np.mean(spacing) or swing < 1e-3:
        return None
    return {"period": float(np.mean(spacing)), "amplitude": swing, "cycles": len(idx)}


def focusing_of(rows, predicted: float | None) -> dict | None:
    """{'growth_rate', 'drift' (its change over the samples), 'R'} when max A grows exponentially at a fixed place at the rate the
    strain law predicts (``predicted``, exact.focusing_rate: a constant d ln max A / dt within
    FOCUS_TOL of it; a finite-time blow-up has it increase), else None. Exponential growth of
    another origin (alpha = 0, M = 0, d V0 > Gamma: parcels reach the centre at the rate d V0)
    is left to settle to its singular steady state."""
    h = np.asarray(rows, dtype=float).reshape(-1, 4)
    if predicted is None or len(h) < FOCUS_ROWS + 1 or h[-1, 1] < FOCUS_A:
        return None
    last = h[-FOCUS_ROWS - 1:]
    g = np.diff(np.log(last[:, 1])) / np.diff(last[:, 0])
    if (g.min() <= 0 or np.ptp(g) > FOCUS_TOL * g.mean() or np.ptp(last[:, 2]) > FOCUS_AT
            or abs(g[-1] - predicted) > FOCUS_TOL * predicted):
        return None
    return {"growth_rate": float(g[-1]), "drift": float(abs(g[-1] - g[0])), "R": float(last[-1, 2])}


def crossing_time(rows, level: float) -> float | None:
    """When max A (history rows) first reached ``level``: log-linear between the samples around it."""
    h = np.asarray(rows, dtype=float).reshape(-1, 4)
    above = np.flatnonzero(h[:, 1] >= level)
    if len(above) == 0:
        return None
    i = int(above[0])
    if i == 0:
        return float(h[0, 0])
    (t0, a0), (t1, a1) = h[i - 1, :2], h[i, :2]
    return float(t0 + np.log(level / a0) / np.log(a1 / a0) * (t1 - t0))
