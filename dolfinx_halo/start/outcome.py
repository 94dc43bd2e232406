"""What the uniform start does, as a number with its convergence: the parcel
march (:mod:`.characteristics`) on a ladder of resolutions and tolerances.

:func:`follow` is one march: it stops at a blow-up (the root of a node's 1 / A),
when the density profile on fixed radii has settled (its largest change rate
below ``settle`` times max A), or at ``T_max``. :func:`what_the_start_does`
runs the ladder and says 'collapse' (blow_up_time with blow_up_time_error from
the ladder in cells AND in rtol, t_growth, where, the exponent, the largest A
reached), 'settles' (the settled profile, t_settled), 'oscillation' (period) or
'undecided' (why), each with every level's numbers.
"""

import numpy as np

from .cells import Cells
from ..exact import focusing_rate
from .characteristics import Characteristics
from .events import FOCUS_A, GROWTH, R_CORE, blow_up_facts, crossing_time, focusing_of, oscillation_of

#: settled: A and e at a fixed age since entry change by less than SETTLE of their largest value per unit time
SETTLE = 1e-6
#: the ladder: cells n, 2n, 4n at the tight tolerance, and the finest cells at RTOL_LOOSE
CELLS, RTOL, RTOL_LOOSE = 100, 1e-9, 1e-7
#: a march given a target stops once it has come nearer to it at this many samples in a row
NEARING = 10
#: an oscillation is confirmed where its period at 2 n cells is within AGREE of the one at n
AGREE = 0.02
#: a march gives up (undecided) after this many steps (2-6 s on one core with 100-600 cells)
MAX_STEPS = 20_000
#: the profile the settled state is compared on (R from 0 to 1)
RADII = np.linspace(0.0, 1.0, 201)


def profile(s: Cells, d: int, radii=RADII) -> tuple[np.ndarray, np.ndarray]:
    """(A, e) at fixed radii: linear in R between the cells' middles, the innermost
    cell's values inside its middle, the boundary cell's outside its."""
    R = s.centres(d)
    _, A, e = s.fields()
    return np.interp(radii, R, A), np.interp(radii, R, e)


def distance(s: Cells, d: int, target) -> float:
    """How far the cells' profile is from a target (radii, A there, _): max |A - A_target| /
    max |A_target| at the target's radii."""
    radii, A, _ = target
    return float(np.max(np.abs(profile(s, d, radii)[0] - A)) / np.max(np.abs(A)))


class Watch:
    """Observes a march: every ``every`` time units (where a node enters) max A, where it
    is and the settling rate (history rows (t, max A, R of max, rate)); stops when settled
    or near the target, and records when max A first passes GROWTH.

    The settling rate compares parcels of the same age: in a steady state A and e at a
    given age since entry do not change, so rate = max |u(age, t) - u(age, t - dt)| / dt
    over the cells outside R_CORE whose age is held at both samples (a cell is born every ``period``
    and the samples fall where one enters; merged cells left out; a parcel at rest, whose own
    A, e and outer edge hold, counts as steady where it is), the change of what the
    core (the material present at T = 0) holds and of C(t), each relative to the largest
    value; settled below ``settle``.
    No interpolation enters it, so nothing jitters."""

    def __init__(self, d, every, period, C_of, settle=SETTLE, target=None, focus_rate=None):
        self.d, self.every, self.period, self.settle, self.C_of = d, every, period, settle, C_of
        self.rows, self.t_growth, self.last, self.next = [], None, None, every
        #: (radii, A there, how near): stop 'near' once the profile is that near the target
        #: (:func:`distance`) and has come nearer at each of the last NEARING samples
        self.target, self.distances = target, []
        self.focus, self.focus_rate = None, focus_rate  # the strain law's focusing rate (or None)

    def _by_age(self, s: Cells):
        """(t, {age in birth periods: (A, e)} of every regular cell but the innermost and the
        merged ones (a merged cell's values depend on when it merged), C(t), what the innermost
        cell holds while it is the initial material (it has no partner of its age; else None),
        and the total mass)."""
        vol, A, e = s.fields()
        R = np.maximum(s.edges(), 0.0) ** (1.0 / self.d)  # (outer edges)
        plain = np.flatnonzero(~s.merged[1:-1] & (R[1:-1] > R_CORE)) + 1
        ages = np.rint((s.t - s.born[plain]) / self.period).astype(np.int64)
        births = np.rint(s.born[plain] / self.period).astype(np.int64)
        held = dict(zip(ages.tolist(), zip(A[plain].tolist(), e[plain].tolist(), births.tolist(), R[plain].tolist())))
        core = np.array([A[0] * vol[0], e[0] * vol[0]]) if s.original and R[0] > R_CORE else None
        return s.t, held, self.C_of(s), core, s.mass()

    def _rate(self, now):
        """The largest of: the relative change per unit time of each cell's A and e at its age,
        of C (relative to max(|C|, 1)) and of the initial material's content (relative to the
        droplet's)."""
        if self.last is None:
            return np.inf
        (t0, old, C0, core0, _), (t1, new, C1, core1, mass) = self.last, now
        common = sorted(old.keys() & new.keys())
        if len(common) < 4:
            return np.inf
        a, b = np.array([new[k][:2] for k in common]), np.array([old[k][:2] for k in common])
        by_age = np.max(np.abs(a - b) / np.maximum(np.maximum(np.abs(a), np.abs(b)), 1e-300), axis=1)
        # a parcel at rest (its own A, e and outer edge held) is steady where it is, whatever its age's
        # partner does (a stagnant region one old parcel fills has no partner of its age)
        parcel = {v[2]: v for v in old.values()}
        own = np.array([_held_change(new[k], parcel.get(new[k][2])) for k in common])
        change = [float(np.max(np.minimum(by_age, own))), abs(C1 - C0) / max(abs(C1), 1.0)]
        if core0 is not None and core1 is not None:
            change.append(np.max(np.abs(core1 - core0) / np.maximum(np.abs(mass), 1e-300)))
        return float(max(change) / (t1 - t0))

    def __call__(self, s: Cells):
        A = s.A
        if self.t_growth is None and A.max() >= GROWTH:
            self.t_growth = s.t
        if s.t < self.next * (1 - 1e-12):
            return None
        self.next = s.t + self.every
        ages = self._by_age(s)
        rate = self._rate(ages)
        self.last = ages
        j = int(np.argmax(A))
        self.rows.append((s.t, float(A.max()), float(s.centres(self.d)[j]), rate))
        if rate < self.settle:
            return "settled"
        self.focus = focusing_of(self.rows, self.focus_rate)
        if self.focus is not None:
            return "focusing"
        if self.target is not None:
            self.distances.append(distance(s, self.d, self.target))
            last = self.distances[-NEARING - 1:]
            if len(last) > NEARING and last[-1] < self.target[2] and all(b < a for a, b in zip(last[:-1], last[1:])):
                return "near"
        return None


def _held_change(now, before) -> float:
    """How much one parcel (A, e, birth, outer R) changed between two samples: its A and e
    relative to themselves, its outer edge relative to the radius (inf when it was not there)."""
    if before is None:
        return np.inf
    (A1, e1, _, R1), (A0, e0, _, R0) = now, before
    return max(abs(A1 - A0) / max(abs(A1), abs(A0), 1e-300), abs(e1 - e0) / max(abs(e1), abs(e0), 1e-300),
               abs(R1 - R0))


def follow(params, d: int, cells: int = CELLS, rtol: float = RTOL, T_max: float | None = None,
           radius: float = 1.0, target=None, max_steps: int = MAX_STEPS) -> dict:
    """One march from the uniform start (see the module docstring): a dict with
    'kind' ('collapse', 'settles' or 'running' at T_max or a step underflow),
    its numbers, the history and the final Cells ('state')."""
    T_max = T_max if T_max is not None else 100.0 / min(1.0, params.Gamma)
    march = Characteristics(params, d, cells, rtol, radius)
    s = march.start()
    every = march.period * max(1, round(min(0.05, 0.5 / max(params.Gamma, 1.0, params.V0)) / march.period))
    watch = Watch(d, every, march.period, lambda s: march.rates(s, s.x, s.a, s.b)[3], target=target,
                  focus_rate=focusing_rate(params))
    reason, top = march.advance(s, T_max, observe=watch, max_steps=max_steps)
    out = {"cells": cells, "rtol": rtol, "t_end": s.t, "cells_held": len(s.x), "t_growth": watch.t_growth,
           "history": np.array(watch.rows).reshape(-1, 4), "state": s, "stopped": reason}
    if reason == "blow-up":
        out.update(kind="collapse", blow_up_time=top["t_star"], where=top["where"], R=top["R"],
                   born=top["born"], max_A=top["max_A"], exponent=1.0,
                   du_dt=top["du_dt"])
    elif reason == "focusing":
        R = watch.focus["R"]
        out.update(kind="focusing", growth_rate=watch.focus["growth_rate"], drift=watch.focus["drift"],
                   where="centre" if R < 1e-3 else "shell", R=R, max_A=float(s.A.max()),
                   t_focus=crossing_time(watch.rows, FOCUS_A))
    elif reason in ("settled", "near"):  # near: converging to the target, within its distance
        out.update(kind="settles", t_settled=s.t, near_target=reason == "near")
    else:
        out.update(kind="running")
    return out


def _level(m: dict) -> dict:
    """A march's numbers (no state, no history): one rung of the ladder."""
    keep = ("cells", "rtol", "kind", "blow_up_time", "t_growth", "where", "R", "max_A", "exponent", "t_settled",
            "t_end", "cells_held", "growth_rate", "t_focus")
    return {k: m[k] for k in keep if k in m}


def what_the_start_does(params, d: int, cells: int = CELLS, T_max: float | None = None, radius: float = 1.0,
                        target=None, max_steps: int = MAX_STEPS, collapse_only: bool = False) -> dict:
    """The uniform start's fate, as numbers with their convergence (see the module
    docstring). A collapse (seen at ``cells``, rtol RTOL_LOOSE) is marched at 2, 4 and 8
    times the cells (rtol RTOL) and at 8 times with RTOL_LOOSE: blow_up_time is the finest,
    blow_up_time_error the sum of the last change in cells (an upper bound of the finest
    level's error when the changes shrink at first order or faster) and the change in
    rtol; a ladder whose changes do not shrink is 'undecided'. A settled start is marched
    again at 2 cells (its profile compared), unless it came near the target. Every rung's
    numbers are in 'ladder'. Radii (R, profile_r) are in droplet radii: a droplet of
    ``radius`` is the unit one with V0 / radius.
    ``target`` (radii, A there, a distance): a march stops as settled once it comes
    nearer to it NEARING samples in a row and is within the distance (the state it
    converges to is that one); a settled outcome then has 'target_distance'."""
    def follow_at(n, rtol, steps=None, horizon=None) -> dict:
        """A rung of n cells: a budget of max_steps per ``cells`` (a birth every period / (n / cells));
        an event seen at the first level is looked for up to twice its time."""
        steps = steps if steps is not None else max_steps * max(1, n // cells)
        return follow(params, d, n, rtol, horizon or T_max, radius, target, steps)

    first = follow_at(cells, RTOL_LOOSE)
    seen = min(2.0 * first["t_end"], T_max or np.inf)  # (a collapse, a focusing: where the rungs look)
    if first["kind"] == "collapse":
        rungs = [follow_at(n, RTOL, horizon=seen) for n in (2 * cells, 4 * cells, 8 * cells)]
        loose = follow_at(8 * cells, RTOL_LOOSE, horizon=seen)
        ladder = [*rungs, loose]
        for m in ladder:
            if m["kind"] == "collapse":
                m.update(blow_up_facts(m))
        if any(m["kind"] != "collapse" for m in ladder):
            return {"kind": "undecided", "reason": "the collapse is not on every rung of the ladder",
                    "ladder": [_level(m) for m in ladder]}
        t = [m["blow_up_time"] for m in rungs]
        d1, d2 = t[1] - t[0], t[2] - t[1]
        time_part = abs(loose["blow_up_time"] - t[2])
        if abs(d2) > 0.5 * abs(d1) and abs(d2) > 10 * RTOL * abs(t[2]):  # (changes at the rtol: converged)
            return {"kind": "undecided", "reason": f"the blow-up time does not converge in cells ({t[0]:.6g}, "
                    f"{t[1]:.6g}, {t[2]:.6g} at {2 * cells}, {4 * cells}, {8 * cells})",
                    "ladder": [_level(m) for m in ladder]}
        g = [m["t_growth"] for m in rungs]
        g_error = None if None in g else (abs(g[2] - g[1]) + abs((loose["t_growth"] or g[2]) - g[2])
                                          + rungs[2]["t_growth_spread"])
        best = rungs[2]
        return {"kind": "collapse", "blow_up_time": t[2], "blow_up_time_error": abs(d2) + time_part,
                "space_error": abs(d2), "time_error": time_part, "order": _order(d1, d2),
                "t_growth": g[2], "t_growth_error": g_error, "where": best["where"],
                "R": 0.0 if best["where"] == "centre" else best["R"] * radius, "born": best["born"],
                "exponent": best["exponent"], "max_A": best["max_A"], "ladder": [_level(m) for m in ladder]}
    if first["kind"] == "focusing" and not collapse_only:
        rungs = [follow_at(2 * cells, RTOL_LOOSE, horizon=seen),
                 follow_at(2 * cells, RTOL_LOOSE / 10, 6 * max_steps, horizon=seen)]
        return _focusing(first, rungs, params, radius)
    if collapse_only and first["kind"] != "collapse":
        return {"kind": "no collapse", "reason": f"no blow-up within T = {first['t_end']:.4g}",
                "ladder": [_level(first)]}
    if first["kind"] == "settles" and first.get("near_target"):  # converging to the target, within a
        A, e = profile(first["state"], d)                        # quarter of its tolerance: no rerun
        return {"kind": "settles", "t_settled": first["t_settled"], "profile_r": RADII, "profile_A": A,
                "profile_e": e, "profile_change": None, "near_target": True,
                "target_distance": distance(first["state"], d, target), "ladder": [_level(first)]}
    if first["kind"] == "settles":
        again = follow_at(2 * cells, RTOL_LOOSE)
        ladder = [_level(first), _level(again)]
        if again["kind"] != "settles":
            return {"kind": "undecided", "reason": f"settles on {cells} cells, not on {2 * cells}", "ladder": ladder}
        A1, A2 = profile(first["state"], d)[0], profile(again["state"], d)[0]
        inner = RADII > RADII[1] * 0.5  # the centre's node value is no number of a singular state
        near = {} if target is None else {"target_distance": distance(again["state"], d, target)}
        return {"kind": "settles", "t_settled": again["t_settled"], "profile_r": RADII, **near,
                "profile_A": A2, "profile_e": profile(again["state"], d)[1],
                "profile_change": float(np.max(np.abs(A2 - A1)[inner]) / np.max(A2[inner])), "ladder": ladder}
    oscillation = oscillation_of(first["history"])
    if oscillation is not None:  # confirmed at 2 n cells: the period within AGREE
        again = follow_at(2 * cells, RTOL_LOOSE)
        fine = oscillation_of(again["history"]) if again["kind"] == "running" else None
        ladder = [{**_level(first), **oscillation}, {**_level(again), **(fine or {})}]
        if fine is not None and abs(fine["period"] - oscillation["period"]) <= AGREE * fine["period"]:
            return {"kind": "oscillation", **fine, "period_error": abs(fine["period"] - oscillation["period"]),
                    "ladder": ladder}
        return {"kind": "undecided", "reason": f"an oscillation on {cells} cells (period "
                f"{oscillation['period']:.4g}), not the same on {2 * cells}", "ladder": ladder}
    why = {"max_steps": f"its budget of {MAX_STEPS} steps", "T": f"its horizon T = {first['t_end']:.4g}"}
    A, e = profile(first["state"], d)  # where it got to (a Newton start for the steady search)
    return {"kind": "undecided", "reason": f"the march neither settled nor blew up by T = {first['t_end']:.4g} "
            f"({why.get(first['stopped'], first['stopped'])})", "ladder": [_level(first)],
            "profile_r": RADII, "profile_A": A, "profile_e": e}


def _focusing(first, rungs, params, radius):
    """An exponential focusing seen at n cells, marched again at 2n cells and at 2n with a tenth of
    the rtol: its rate from the finest, the error from both changes and the finest's drift over its
    last samples; the rate the dense material's
    strain law predicts (exact.focusing_rate) beside it."""
    ladder = [_level(m) for m in (first, *rungs)]
    if any(m["kind"] != "focusing" for m in rungs):
        return {"kind": "undecided", "reason": f"an exponential focusing on {first['cells']} cells, not on every "
                f"rung of the ladder", "ladder": ladder}
    rates = [m["growth_rate"] for m in (first, *rungs)]
    best = rungs[1]
    return {"kind": "focusing", "growth_rate": rates[2], "growth_rate_error": abs(rates[1] - rates[0]) +
            abs(rates[2] - rates[1]) + best["drift"], "predicted_rate": focusing_rate(params), "where": best["where"],
            "R": 0.0 if best["where"] == "centre" else best["R"] * radius, "t_focus": best["t_focus"],
            "max_A": best["max_A"], "ladder": ladder}


def _order(d1, d2):
    return float(np.log2(abs(d1 / d2))) if d2 != 0 and d1 != 0 else None
