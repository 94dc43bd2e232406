"""Closed forms the model is checked against.

Inelastic network (alpha = 0, M = 0), unit ball of dimension d: the steady
velocity is V = -V0 R and

    A(R) = c + (1 - c) R^(Gamma/V0 - d),   c = B / (Gamma - d V0),
    e(R) = c' + (e_b - c') R^(1/V0 - d),   c' = 1 / (1 - d V0),

so with B = 0 the density rises toward the centre iff V0 > Gamma / d (the
paper writes 'V0 > 3 Gamma' for d = 3). For any alpha and M with the linear
relaxation law the steady volume means are exact: mean A = (d V0 + B) / Gamma,
mean e = 1 + d V0 e_b.
"""

from typing import Any

import numpy as np


def density_alpha0(R, Gamma, V0, B=0.0, d=3) -> Any:
    """Steady A(R) of the inelastic network (R: numbers, an array or a UFL
    expression)."""
    c = B / (Gamma - d * V0)
    return c + (1.0 - c) * R ** (Gamma / V0 - d)


def strain_alpha0(R, V0, e_b=1.0, d=3) -> Any:
    """Steady e(R) of the inelastic network, linear relaxation law:
    e = c + (e_b - c) R^(1/V0 - d), c = 1 / (1 - d V0)."""
    c = 1.0 / (1.0 - d * V0)
    return c + (e_b - c) * R ** (1.0 / V0 - d)


def location_alpha0(Gamma, V0, d=3) -> str:
    """Where the steady A of the inelastic network (B = 0) is largest:
    'centre' if V0 > Gamma / d, 'edge' if V0 < Gamma / d (flat if equal)."""
    ratio = Gamma / V0 - d
    return "centre" if ratio < 0 else ("edge" if ratio > 0 else "flat")


def mean_density(Gamma, V0, B=0.0, d=3) -> float:
    """Steady volume mean of A (any alpha, M; unit ball)."""
    return (d * V0 + B) / Gamma


def mean_strain(V0, e_b=1.0, d=3) -> float:
    """Steady volume mean of e (linear relaxation law; unit ball)."""
    return 1.0 + d * V0 * e_b


def mean_density_in_time(t, Gamma, V0, B=0.0, d=3) -> float | np.ndarray:
    """Volume mean of A at time t from the uniform start A = 1 (any alpha, M; unit
    ball): mass balance d<A>/dt = d V0 + B - Gamma <A> closes by itself."""
    a_inf = mean_density(Gamma, V0, B, d)
    return a_inf + (1.0 - a_inf) * np.exp(-Gamma * np.asarray(t, dtype=float))


def collapse_alpha0(Gamma, V0, M, B=0.0, d=3, eta_bar=1.0, growth=100.0) -> dict[str, float | None]:
    """Blow-up of the inelastic network (alpha = 0) with myosin M > 0 from the
    uniform start, in the unit ball of dimension d: with c(t) = M <A>(t) - d V0
    eta_bar (closed by :func:`mean_density_in_time`), a parcel that enters at time
    tau (A = 1; the material present at T = 0 is tau = 0) obeys the Riccati law
    dA/dt = B - A (Gamma + c / eta_bar) + M A^2 / eta_bar, in u = 1 / A the regular
    du/dt = -B u^2 + u (Gamma + c / eta_bar) - M / eta_bar. Returns {'t_star': the
    first time some parcel's u reaches 0, 'tau': that parcel's entry time (0: the
    centre), 't_growth': the first time some parcel's A reaches ``growth``}; t_star
    None when no parcel blows up by 50 / min(1, Gamma). Quadrature to rtol 1e-12."""
    from scipy.integrate import solve_ivp
    from scipy.optimize import minimize_scalar

    k = 1.0 / eta_bar
    horizon = 50.0 / min(1.0, Gamma)

    def rhs(t, u) -> np.ndarray:
        c = M * mean_density_in_time(t, Gamma, V0, B, d) - d * V0 / k
        return -B * u * u + u * (Gamma + k * c) - k * M

    def first(tau, level, until=np.inf) -> float:
        event: Any = lambda t, u: u[0] - level  # noqa: E731
        event.terminal, event.direction = True, -1
        gone: Any = lambda t, u: u[0] - 1e12  # noqa: E731  (dissolved: it will not blow up)
        gone.terminal = True
        end = min(tau + horizon, until)
        if end <= tau:
            return np.inf
        sol = solve_ivp(rhs, (tau, end), [1.0], method="DOP853", rtol=1e-12, atol=1e-14, events=(event, gone))
        return float(sol.t_events[0][0]) if len(sol.t_events[0]) else np.inf

    def earliest(level) -> tuple[float, float]:
        t0 = first(0.0, level)
        grid = np.linspace(0.0, t0 if np.isfinite(t0) else horizon, 41)[1:]
        times = [first(tau, level, t0) for tau in grid]
        i = int(np.argmin(times))
        if not times[i] < t0:
            return t0, 0.0
        lo, hi = grid[max(i - 1, 0)] if i else 0.0, grid[min(i + 1, len(grid) - 1)]
        best = minimize_scalar(lambda tau: first(tau, level), bounds=(lo, hi), method="bounded",
                               options={"xatol": 1e-10})
        return (float(best.fun), float(best.x)) if best.fun < times[i] else (times[i], float(grid[i]))

    t_star, tau = earliest(0.0)
    t_growth, _ = earliest(1.0 / growth)
    return {"t_star": t_star if np.isfinite(t_star) else None, "tau": tau,
            "t_growth": t_growth if np.isfinite(t_growth) else None}


def focusing_rate(params) -> float | None:
    """The rate of the start's exponential focusing, G ~ A (nu = 1, alpha > 0, M > 0): dense
    material holds the strain where its stress stays bounded, alpha (e* - 1) = M, and is
    compressed at the rate its relaxation law keeps that strain at, -D = -R(e*) / e*, so
    d ln A / dt -> -D - Gamma (docs/numerics.md); None for another law or a rate <= 0."""
    if params.nu != 1.0 or params.alpha <= 0.0 or params.M <= 0.0:
        return None
    e = 1.0 + params.M / params.alpha
    relax = (e - 1.0) ** 2 if params.relaxation == "quadratic" else e - 1.0
    rate = relax / e - params.Gamma
    return float(rate) if rate > 0 else None
