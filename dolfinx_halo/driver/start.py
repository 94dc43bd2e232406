"""Does the uniform start reach the steady answer? (summary.json's
``reached_from_start`` and ``from_start``.)

In radial symmetry the start is marched along its characteristics
(:func:`dolfinx_halo.start.outcome.what_the_start_does`, rank 0, broadcast):

* it collapses (a converged blow-up time): ``reached_from_start`` false, and a
  steady answer becomes no answer (status 'unresolved', the check
  'reached_from_start' failed, the collapse as the run's diagnosis);
* it settles to the answer's profile (within REACHED of max A on the resolved radii):
  true, with the time it settles at;
* it settles elsewhere, oscillates, or the march is undecided: false (the other
  state's peak; the check fails) or null (the reason), respectively.

Other geometries, time-accurate runs and cases with ``from_start`` off get null
and the reason.
"""

import numpy as np

from ..start.events import FOCUS_A, R_CORE  # (the march itself, compiled, is imported where it runs)
from .policy import policy_for


#: the settled profile agrees with the steady answer's within this fraction of max A
#: (or 5 times the march's own change from cells to 2 cells, if larger)
REACHED = 0.02


def check_start(geometry, params, profile, centre, comm, fate=None) -> dict:
    """{'reached_from_start': True/False/None, 'from_start': the march's outcome,
    'reason': why null}; ``profile`` the steady answer's profile columns (rank 0),
    ``centre`` its centre report (resolved_to); ``fate``: the march already done
    (the answer was found from its settled profile)."""
    out = None
    if comm.rank == 0:
        radius = geometry.radius()
        target = _target(profile, centre, radius)
        if fate is None:
            fate = policy_for(geometry).start_fate(geometry, params, target=target)
        elif fate["kind"] == "settles":
            fate = {**fate, "target_distance": _distance(fate, target)}
        out = {"reached_from_start": None, "reason": f"the start is marched in radial symmetry only (the "
               f"{geometry.name} has no such reduction)"} if fate is None else \
            {**_verdict(fate, profile, centre, radius), "from_start": _plain(fate)}
    return comm.bcast(out, root=0)


#: the diagnosis of a time-accurate run without an answer asks only whether the start collapses by
#: its T, within this many steps of the march (a few seconds: collapses come early)
DIAGNOSIS_STEPS = 10_000


def fate_of_start(geometry, params, comm, T=None, collapse_only=False) -> dict | None:
    """What the uniform start does (rank 0's march, broadcast; the settled profile
    kept): the outcome, or None where the geometry has no march. ``collapse_only``
    (a time-accurate run's diagnosis): only whether it collapses by T, within
    DIAGNOSIS_STEPS steps."""
    fate = None
    if comm.rank == 0:
        options = {"max_steps": DIAGNOSIS_STEPS, "collapse_only": True} if collapse_only else {}
        fate = policy_for(geometry).start_fate(geometry, params, T_max=T, **options)
    return comm.bcast(fate, root=0)


def march_diagnosis(model, params, steady, T, tol) -> tuple[str | None, dict | None]:
    """A run without an answer, asked first what its uniform start does (radial
    geometries): ('diagnosis', the collapse or oscillation as the run's diagnosis),
    ('settled', fate) with ``model`` holding the state Newton certified from the
    march's settled profile (a steady search only), or (None, fate or None): the
    probe's turn."""
    fate = fate_of_start(model.geometry, params, model.comm, T if not steady else None, collapse_only=not steady)
    if fate is None:
        return None, None
    if fate["kind"] == "collapse" and (steady or T is None or fate["blow_up_time"] <= T):
        return "diagnosis", {"method": "characteristics", **_plain(fate)}
    if steady and fate["kind"] == "oscillation":
        return "diagnosis", {"method": "characteristics", **_plain(fate), "reason": oscillation_in_words(fate)}
    if fate["kind"] == "focusing":
        return "diagnosis", {"method": "characteristics", **_plain(fate), "reason": focusing_in_words(fate)}
    if steady and "profile_A" in fate and _newton_from(model, fate, tol):  # settled, or where it got to
        return "settled", fate
    return None, fate


def _newton_from(model, fate, tol):
    """Newton (from the current state, PTC first) from the march's settled profile on the model's mesh."""
    from .strategies.newton import certify_current

    radius = model.geometry.radius()
    model.geometry.set_profile(model, {"r": np.asarray(fate["profile_r"]) * radius,
                                       "A": np.asarray(fate["profile_A"]), "e": np.asarray(fate["profile_e"])})
    model.solve_velocity()
    return certify_current(model, tol)


def _compared(profile, centre, radius):
    """(r in droplet radii, the mask of r compared): r >= R_CORE and outside a singular centre's core."""
    r = np.asarray(profile["r"]) / radius
    inner = max(R_CORE, centre.get("resolved_to", 0.0) / radius if centre.get("singular") else 0.0)
    return r, r >= inner


def _target(profile, centre, radius):
    """The answer's profile where it is compared (in droplet radii), and how near counts as
    converging to it (a quarter of REACHED)."""
    r, keep = _compared(profile, centre, radius)
    return r[keep], np.asarray(profile["A"])[keep], REACHED / 4


def _distance(fate, target):
    """max |A_settled - A_answer| / max |A_answer| at the answer's compared radii."""
    radii, A, _ = target
    return float(np.max(np.abs(np.interp(radii, fate["profile_r"], fate["profile_A"]) - A)) / np.max(np.abs(A)))


def _verdict(fate, profile, centre, radius):
    kind = fate["kind"]
    if kind == "collapse":
        return {"reached_from_start": False, "reason": "the start blows up first"}
    if kind == "focusing":
        return {"reached_from_start": False, "reason": "the start focuses: its density grows without bound"}
    if kind == "oscillation":
        return {"reached_from_start": False, "reason": oscillation_in_words(fate)}
    if kind != "settles":
        return {"reached_from_start": None, "reason": fate["reason"]}
    gap = fate["target_distance"]
    limit = max(REACHED, 5.0 * (fate["profile_change"] or 0.0))
    fate["difference"] = gap
    if gap <= limit:
        return {"reached_from_start": True, "difference": gap, "limit": limit}
    j = int(np.argmax(fate["profile_A"][1:])) + 1
    return {"reached_from_start": False, "difference": gap, "limit": limit,
            "reason": f"the start settles to another state (peak A = {fate['profile_A'][j]:.4g} at R = "
                      f"{fate['profile_r'][j] * radius:.3g}; {100 * gap:.2g} % of max A from this one)"}


def _plain(fate):
    """The outcome as JSON-able numbers (the settled profile left out: profile.csv holds the answer's)."""
    return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in fate.items()
            if not k.startswith("profile_")}


def collapse_in_words(fate) -> str:
    """One phrase for a converged collapse of the start."""
    where = "at the centre" if fate["where"] == "centre" else f"on the shell R = {fate['R']:.3g}"
    growth = "" if fate.get("t_growth") is None else f"max A 100-fold by T = {fate['t_growth']:.5g}; "
    law = "" if fate.get("exponent") is None else f"A ~ (T* - T)^-{fate['exponent']:.3g}; "
    return (f"collapse: the uniform start blows up {where} at T* = {fate['blow_up_time']:.5g} +- "
            f"{fate['blow_up_time_error']:.1g} ({growth}{law}marched along its characteristics, converged in "
            f"cells and rtol)")


def oscillation_in_words(fate) -> str:
    """One phrase for an oscillation of the start (confirmed at twice the cells)."""
    n = fate["ladder"][0]["cells"]
    return (f"the start oscillates: period {fate['period']:.4g} +- {fate['period_error']:.1g}, amplitude "
            f"{100 * fate['amplitude']:.2g} % of max A ({fate['cycles']} cycles, on {2 * n} cells as on {n})")


def focusing_in_words(fate) -> str:
    """One phrase for an exponential focusing of the start."""
    where = "at the centre" if fate["where"] == "centre" else f"on the shell R = {fate['R']:.4g}"
    rate = f"{fate['growth_rate']:.6g} +- {fate['growth_rate_error']:.1g}"
    law = fate.get("predicted_rate")
    law = "" if law is None else f" (the dense material's strain law: {law:.6g})"
    return (f"focusing: the uniform start's density grows without bound {where}, exponentially at the rate "
            f"{rate}{law}; max A {FOCUS_A:g} by T = {fate['t_focus']:.4g}: no bounded steady state is reached")


def start_in_words(facts) -> str:
    """One phrase: what the start does."""
    fate = facts.get("from_start") or {}
    if fate.get("kind") == "collapse":
        return f"{collapse_in_words(fate)}, before any steady state"
    if fate.get("kind") == "focusing":
        return focusing_in_words(fate)
    if facts.get("reached_from_start"):
        return f"the uniform start settles to it by T = {fate['t_settled']:.3g}"
    return facts.get("reason", "")
