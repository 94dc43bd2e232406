"""Why a run has no answer: the probe and its diagnosis.

The probe follows the model's own dynamics: adaptive BDF2 from the uniform
state (A = 1, e = 1) on the geometry's uniform mesh at the probe's cells
(Policy.probe_cells), to PROBE_TIME / min(1, Gamma) or Policy.probe_steps steps,
recording after each step the largest A, where it is, the smallest A and the
mean rates |dA/dT|, |de/dT|. Its history is classified (:func:`classify`):

* ``settles``      the rates fall below SETTLED: a steady state the time loop
                   reaches (the steady search missed it; Newton goes on from it);
* ``collapse``     the largest A grows by COLLAPSE_GROWTH or more and its growth
                   rate g = d ln max A / dT increases: the time it took (t_growth),
                   the blow-up time T* and exponent from 1 / g = (T* - T) / gamma;
* ``oscillation``  the rates do not decay and max A has at least MIN_CYCLES
                   maxima of sustained amplitude, regularly spaced: the period;
* none of these    then Newton from the probe's last state: a state found there
                   with a growth rate > 0 is ``unstable`` (its rate), else the
                   diagnosis is ``solver_failure`` with what was tried.

A collapse or an oscillation is an event on the mesh: it is confirmed on a ladder
of finer meshes (2n, then 4n: two neighbouring levels agreeing within AGREE in
t_growth or the period), else it is the mesh's, not the model's
(``solver_failure``, every level's number given). See docs/numerics.md,
"Runs without an answer".
"""

import time
from typing import Any

import numpy as np

from ..evaluation import global_extremum
from .checks import TIME_ERROR
from .policy import policy_for
from .result import Result, stability_facts
from .start import collapse_in_words
from .trackers import Tracker

PROBE_TIME = 100.0
#: the probe's error tolerance; a time-accurate run's probe that reaches T with a summed error
#: above TIME_ERROR is run again at the rtol that bound asks (not below MIN_RTOL)
PROBE_RTOL, MIN_RTOL = 1e-3, 1e-6
#: mean rates below this: settled
SETTLED = 1e-7
#: a collapse: the largest A at least this many times its start; the probe stops at TOP_GROWTH times
COLLAPSE_GROWTH, TOP_GROWTH = 100.0, 1e6
#: an oscillation: at least this many maxima of max A in the second half, their spacing regular
#: (coefficient of variation below REGULAR), their amplitude sustained (last / first above SUSTAINED)
MIN_CYCLES, REGULAR, SUSTAINED, AMPLITUDE = 3, 0.25, 0.5, 1e-3
#: the confirmation on finer meshes: relative agreement of the growth time (or the period) on two
#: neighbouring levels of the ladder n, 2n, 4n (CONFIRM_LEVELS meshes at most)
AGREE, CONFIRM_LEVELS = 0.02, 3
#: what a diagnosis can be ('focusing': the march's exponential growth, driver/start.py; 'not_probed':
#: a 3D mesh, where no probe runs)
KINDS = ("settles", "collapse", "focusing", "oscillation", "unstable", "step_too_large", "solver_failure",
         "not_probed")


class History(Tracker):
    """Records (T, dT, max A, |x - centre| of it, min A, rate_A, rate_e) after each
    step; stops when settled, when max A reaches TOP_GROWTH times its first value,
    or after ``steps`` steps."""

    def __init__(self, steps, settled=SETTLED):
        self.rows, self.steps, self.settled = [], steps, settled

    def __call__(self, model, state):
        top, x = global_extremum(model.A, "max")
        low, _ = global_extremum(model.A, "min")
        where = float(model.geometry.distance_from_centre(np.asarray(x)[None, :])[0])
        rates = state.rates or (np.nan, np.nan)
        self.rows.append((state.t, state.dt, top, where, low, *rates))
        if top > TOP_GROWTH * self.rows[0][2]:
            self.stop, self.reason = True, f"max A {TOP_GROWTH:g} times its start at T = {state.t:.4g}"
        elif state.rates and max(state.rates) < self.settled:
            self.stop, self.reason = True, f"settled at T = {state.t:.4g}"
        elif len(self.rows) >= self.steps:
            self.stop, self.reason = True, f"{self.steps} steps"

    def array(self) -> np.ndarray:
        return np.array(self.rows, dtype=float).reshape(-1, 7)


def run_probe(geometry, params, cells, comm, T=None, steps=None, rtol=PROBE_RTOL) -> tuple[Any, np.ndarray, Result]:
    """The probe on ``geometry``'s probe mesh (Policy.probe_mesh) at ``cells``: (its
    Model, its history array, the BDF2 Result)."""
    from ..model import Model  # the driver builds Models only here and in refinement
    from .strategies.bdf2 import BDF2

    model = Model(policy_for(geometry).probe_mesh(geometry, params), params, cells, comm=comm)
    model.set_initial_state()
    history = History(steps or policy_for(geometry).probe_steps)
    T = T if T is not None else PROBE_TIME / min(1.0, params.Gamma)
    result = BDF2(T=T, rtol=rtol, guard=False).run(model, [history], check=False)
    return model, history.array(), result


def _time_error_only(result):
    """The rtol a probe to T needs when its only failed check is 'time_error' (its fix), else None."""
    check = result.checks.get("time_error")
    if result.status != "unresolved" or result.failed_checks != ["time_error"] or check is None:
        return None
    # the summed error of BDF2 goes as rtol^(2/3) (N ~ rtol^(-1/3) steps of error rtol each)
    return max(MIN_RTOL, 0.5 * PROBE_RTOL * (TIME_ERROR / max(check["value"], 1e-300)) ** 1.5)


def classify(h) -> tuple[str | None, dict[str, Any]]:
    """(kind, evidence) of a probe history (see the module docstring); kind is
    'settles', 'collapse', 'oscillation' or None."""
    if len(h) == 0:
        return None, {}
    t, top, rates = h[:, 0], h[:, 2], np.nanmax(h[:, 5:7], axis=1)
    if rates[-1] < SETTLED:
        return "settles", {"t_settled": float(t[-1]), "max_A": float(top[-1])}
    if top[-1] >= COLLAPSE_GROWTH * top[0]:
        g = _growth_rates(t, top)
        if g is not None and g[-1][1] > 0:
            evidence = {"t_end": float(t[-1]), "max_A": float(top[-1]), "r_of_max": float(h[-1, 3]),
                        "growth_rate": float(g[-1][1]),
                        # when max A first reaches COLLAPSE_GROWTH times its start: the time compared across meshes
                        "t_growth": float(t[int(np.argmax(top >= COLLAPSE_GROWTH * top[0]))])}
            evidence.update(_blow_up(g))
            if evidence.get("blow_up_time") is not None or g[-1][1] >= 2.0 * g[0][1]:
                return "collapse", evidence
    second = t >= 0.5 * t[-1]
    peaks = [i for i in np.flatnonzero(second)[1:-1] if top[i] > top[i - 1] and top[i] >= top[i + 1]]
    if len(peaks) >= MIN_CYCLES + 1:
        times, spacing = t[peaks], np.diff(t[peaks])
        heights = [top[i] - np.min(top[j:i + 1]) for j, i in zip(peaks[:-1], peaks[1:])]
        mean = float(np.mean(top[second]))
        regular = np.std(spacing) <= REGULAR * np.mean(spacing)
        sustained = heights[-1] >= SUSTAINED * heights[0] and heights[-1] >= AMPLITUDE * mean
        if regular and sustained:
            return "oscillation", {"period": float(np.mean(spacing)), "amplitude": float(heights[-1] / mean),
                                   "cycles": len(peaks), "t_end": float(t[-1]), "first_peak": float(times[0])}
    return None, {"t_end": float(t[-1]), "max_A": float(top[-1]), "rate": float(rates[-1])}


def _growth_rates(t, top):
    """[(t, d ln max A / dT)] over the growth, on at most 20 log-spaced samples of max A
    from its doubling on; None when there are too few."""
    start = int(np.argmax(top >= 2.0 * top[0]))
    levels = np.geomspace(top[start], top[-1], 21)
    idx = sorted({int(np.argmax(top[start:] >= v)) + start for v in levels})
    if len(idx) < 4:
        return None
    lt = np.log(top[idx])
    return [(0.5 * (t[a] + t[b]), (lt[k + 1] - lt[k]) / max(t[b] - t[a], 1e-300))
            for k, (a, b) in enumerate(zip(idx[:-1], idx[1:]))]


def _blow_up(g):
    """Blow-up time and exponent from the last growth rates: 1 / g = (T* - T) / gamma
    is linear in T with slope -1 / gamma (a finite-time blow-up A ~ (T* - T)^-gamma)."""
    tail = g[-min(len(g), 6):]
    tt, inv = np.array([a for a, _ in tail]), np.array([1.0 / b for _, b in tail])
    if len(tail) < 3 or np.any(inv <= 0):
        return {"blow_up_time": None}
    slope, icpt = np.polyfit(tt, inv, 1)
    if slope >= 0:
        return {"blow_up_time": None}
    gamma = -1.0 / slope
    return {"blow_up_time": float(-icpt / slope), "exponent": float(gamma)}


def diagnose(geometry, params, cells, comm, T=None, transient=False) -> dict[str, Any]:
    """The diagnosis of a case with no answer (a dict with 'kind' in KINDS and
    its evidence; with kind 'settles', also 'model': the probe's Model holding
    the state it reached). ``transient``: the run was a time-accurate one to
    ``T`` (its adaptive probe completing to T, or settling before it, means its
    step was too large)."""
    wall0 = time.perf_counter()
    n = policy_for(geometry).probe_cells(geometry, cells)
    model, h, result = run_probe(geometry, params, n, comm, T=T)
    tighter = _time_error_only(result) if transient else None
    if tighter is not None:  # the transient to T, with the error bound met
        model, h, result = run_probe(geometry, params, n, comm, T=T, rtol=tighter)
    kind, evidence = classify(h)
    out = {"probe_cells": n, "probe_steps": len(h), "probe_status": result.status,
           "probe_rtol": PROBE_RTOL if tighter is None else tighter}
    reached = result.status == "completed" or (transient and _time_error_only(result) is not None
                                               and result.t_end >= T * (1 - 1e-9))
    if transient and kind != "collapse" and (reached or kind == "settles"):
        out.update(kind="step_too_large", t_end=float(h[-1, 0]) if len(h) else 0.0,
                   dt_range=[float(h[:, 1].min()), float(h[:, 1].max())] if len(h) else None,
                   time_error=(result.checks.get("time_error") or {}).get("value"))
    elif kind == "settles":
        out.update(kind="settles", model=model, **evidence)
    elif kind in ("collapse", "oscillation"):
        out.update(_confirmed(geometry, params, n, comm, T, kind, evidence))
    else:
        out.update(_unstable_or_failure(model, evidence, result))
        if transient and out["kind"] == "settles":  # a state exists, but the transient to T is unresolved
            out.pop("model")
            out.update(kind="solver_failure", reason=f"a steady state exists (Newton from the probe's last "
                       f"state), but neither the run nor the adaptive probe ({result.status}) resolved the "
                       f"transient to T")
    out["wall_s"] = time.perf_counter() - wall0
    return out


def _confirmed(geometry, params, n, comm, T, kind, evidence):
    """A collapse or oscillation seen on n cells, confirmed on a ladder of meshes: 2n,
    then (if the two disagree) 4n, ... up to CONFIRM_LEVELS meshes; confirmed where two
    neighbouring levels agree within AGREE in the growth time (the period); T* is kept
    only where it agrees there too (its fit scatters more: 8.10 against 8.54 where the
    growth times were 2.064 and 2.070). A level that settles settles the case."""
    key = "t_growth" if kind == "collapse" else "period"
    levels = [(n, kind, evidence)]
    for k in range(1, CONFIRM_LEVELS):
        cells = n * 2 ** k
        model, h, _ = run_probe(geometry, params, cells, comm, T=T)
        fine_kind, fine_evidence = classify(h)
        if fine_kind == "settles":
            return {"kind": "settles", "model": model, "probe_cells": cells, "coarse": kind, **fine_evidence}
        levels.append((cells, fine_kind, fine_evidence))
        (_, k0, e0), (_, k1, e1) = levels[-2:]
        a, b = e0.get(key), e1.get(key)
        if k0 == k1 == kind and a is not None and b is not None and abs(a - b) <= AGREE * abs(b):
            out = {"kind": kind, **e1, "coarse": {key: a, "cells": levels[-2][0]}, "confirmed_cells": cells,
                   "ladder": [(c, kd, ev.get(key)) for c, kd, ev in levels]}
            if kind == "collapse":
                t0, t1 = e0.get("blow_up_time"), e1.get("blow_up_time")
                if t0 is None or t1 is None or abs(t0 - t1) > AGREE * abs(t1):
                    out.update(blow_up_time=None, blow_up_times=[t0, t1])
            return out
    words = ", ".join(f"{c} cells: {kd or 'no event'}" + ("" if ev.get(key) is None else f" {ev[key]:.4g}")
                      for c, kd, ev in levels)
    return {"kind": "solver_failure", "reason": f"the probe's {kind} is not the same on two neighbouring meshes "
            f"within {100 * AGREE:g} % ({words}): the mesh's, not the model's", "coarse": evidence,
            "fine": levels[-1][2], "ladder": [(c, kd, ev.get(key)) for c, kd, ev in levels]}


def _unstable_or_failure(model, evidence, result):
    """Newton from the probe's last state: a state with a positive growth rate is
    'unstable'; otherwise the diagnosis is a solver failure."""
    from .strategies.newton import Newton

    found = Newton(initial="current", fallback=False, stability=True, ptc_from_current=True).run(model, check=False)
    stable, growth, oscillatory = stability_facts(found.stability)
    if found.found and stable is False:
        return {"kind": "unstable", "growth_rate": float(growth), "oscillatory": bool(oscillatory), **evidence}
    if found.found:
        return {"kind": "settles", "model": model, "how": "Newton from the probe's last state", **evidence}
    return {"kind": "solver_failure", "reason": f"the probe ({result.status}: {result.message[:160]}) neither "
            f"settled, collapsed nor oscillated, and Newton from its last state failed", **evidence}


def diagnosis_in_words(diagnosis) -> str:
    """One phrase for a diagnosis."""
    kind = diagnosis.get("kind")
    if diagnosis.get("method") == "characteristics":  # the march of the start (driver/start.py)
        return collapse_in_words(diagnosis) if kind == "collapse" else \
            f"what the uniform start does: {diagnosis['reason']}"
    if kind == "collapse":
        when = diagnosis.get("blow_up_time")
        fits = [t for t in diagnosis.get("blow_up_times") or () if t is not None]
        at = (f"blows up at T* = {when:.3g} (exponent {diagnosis['exponent']:.2g})" if when is not None else
              f"grows at rate {diagnosis['growth_rate']:.3g} (the T* fits, {', '.join(f'{t:.3g}' for t in fits)}, "
              f"do not agree)" if fits else f"grows at rate {diagnosis['growth_rate']:.3g}")
        return (f"collapse: max A grows {COLLAPSE_GROWTH:g}-fold by T = {diagnosis['t_growth']:.3g} (on "
                f"{diagnosis['confirmed_cells']} cells; {diagnosis['coarse']['t_growth']:.3g} on "
                f"{diagnosis['coarse']['cells']}), reaches {diagnosis['max_A']:.3g} at T = {diagnosis['t_end']:.3g} "
                f"(R = {diagnosis['r_of_max']:.2g}) and {at}")
    if kind == "oscillation":
        return (f"oscillation: period {diagnosis['period']:.3g}, amplitude {100 * diagnosis['amplitude']:.2g} % "
                f"of max A ({diagnosis['cycles']} cycles, on {diagnosis['confirmed_cells']} cells as on "
                f"{diagnosis['coarse']['cells']})")
    if kind == "unstable":
        return f"a steady state exists but is unstable: growth rate {diagnosis['growth_rate']:.3g}" + \
            (" (oscillatory)" if diagnosis.get("oscillatory") else "")
    if kind == "step_too_large":
        lo, hi = diagnosis["dt_range"]
        err = diagnosis.get("time_error")
        return (f"the step is too large: adaptive BDF2 (rtol {diagnosis.get('probe_rtol', PROBE_RTOL):.2g}) reaches "
                f"T with dT from {lo:.2g} to {hi:.2g}" +
                ("" if err is None else f" (its summed error estimate {100 * err:.2g} %"
                 f"{'' if err <= TIME_ERROR else ': its own answer is not certified'})"))
    if kind == "settles":
        when = f"the time loop settles at T = {diagnosis['t_settled']:.3g}" if "t_settled" in diagnosis else \
            diagnosis.get("how", "")
        return f"{when}: a steady state exists"
    if kind == "not_probed":
        return f"not diagnosed: {diagnosis['reason']}"
    return f"solver failure: {diagnosis.get('reason', '')}"


def rescue(model, probe, tol) -> Any:
    """The steady state a probe's time loop reached, certified by Newton: on the run's
    own mesh (the state moved across), else on the probe's. The Model holding it, or None."""
    from .strategies.newton import certify_current

    if model.geometry.transfer(probe, model):
        model.solve_velocity()
        if certify_current(model, tol):
            return model
    return probe if certify_current(probe, tol) else None
