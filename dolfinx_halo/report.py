"""What a run reports: the summary.json contract, the profile along a radius
(profile.csv), and the answer in words (the last line of every run)."""

from typing import Any

import numpy as np
from mpi4py import MPI

from .centre import centre_report, resolved_peak
from .compat import DOLFINX_VERSION
from .driver.probe import diagnosis_in_words
from .driver.result import NO_ANSWER
from .evaluation import global_extremum
from .geometry import get_geometry


def profile_columns(model, samples=201) -> dict[str, np.ndarray] | None:
    """r, A, e, V and the stresses along a radius, sorted by r (rank 0; the
    geometry decides where it samples), V the component along it."""
    stresses = model.functionals.stress_fields()
    V = model.velocity_in_Q()
    return model.geometry.profile({"A": model.A, "e": model.e, "V": V, **stresses}, samples)


def peak_memory(comm) -> dict[str, float]:
    """The peak resident memory of the run's processes (MB): the largest rank's, and the sum."""
    import resource

    mine = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: kB
    return {"peak_memory_MB_per_rank": comm.allreduce(mine, op=MPI.MAX),
            "peak_memory_MB_total": comm.allreduce(mine, op=MPI.SUM)}


def summarize(model, case, result, dt, profile) -> dict[str, Any]:
    """The summary.json contract: parameters, sizes, run facts (Result.facts())
    and profile facts (collective; ``profile`` the profile columns on rank 0, where
    a 'core' column is added: 1 where r is below the resolved radius of a singular centre)."""
    geometry = model.geometry
    diag = model.functionals.diagnostics()
    peak = geometry.peak(model.A)
    peak_A, peak_r = peak["peak_A"], peak["peak_r"]
    centre: Any = None  # rank 0's report, then (broadcast) every rank's
    if model.comm.rank == 0:
        centre = centre_report(profile, case.params, geometry.dim)
        profile["core"] = ((profile["r"] < centre["resolved_to"]) & centre["singular"]).astype(float)
        if centre["singular"]:  # no node value at a singular point is a peak
            centre["peak_A"], centre["peak_r"] = resolved_peak(profile, centre)
        # A at the centre (the profile's innermost point: r_min on a graded mesh); none exists
        # at a singular centre
        centre["A_at_centre"] = None if centre["singular"] else float(profile["A"][0])
    centre = model.comm.bcast(centre, root=0)
    centre_A = centre.pop("A_at_centre")
    if centre["singular"]:
        peak_A, peak_r = centre["peak_A"], centre["peak_r"]
        peak["peak_definition"] = "largest resolved"
    core = core_content(diag, centre, profile, geometry.dim, model.comm)
    min_A, _ = global_extremum(model.A, "min")
    max_e, _ = global_extremum(model.e, "max")
    dofs = model.num_dofs
    return {
        "params": case.params.as_dict(),
        "geometry": geometry.name,
        "dimension": geometry.dim,
        "radial": geometry.radial,
        "mesh": geometry.mesh_kind,
        "cells": case.cells,
        "mesh_levels": model.levels,
        "degree": model.degree,
        "vdegree": model.vdegree,
        "dofs": sum(dofs.values()),
        "dofs_per_field": dofs,
        "ranks": model.comm.size,
        "linear_iterations": model.linear_iterations(),
        **peak_memory(model.comm),
        "dt": dt,
        **result.facts(),
        "steady_tol": result.tolerance if case.steady else None,
        "peak_r": peak_r,
        "peak_A": peak_A,
        "peak_node": {"A": peak["peak_A_node"], "r": peak["peak_r_node"]},
        "peak_definition": peak["peak_definition"],
        "centre": centre,
        "singular_centre": centre if centre["singular"] else None,
        "centre_A": centre_A,
        "min_A": min_A,
        "max_e": max_e,
        "mass": diag["mass"],
        "volume": diag["droplet_volume"],
        "mean_A": diag["mean_A"],
        "mean_e": (diag["mesh_strain"] + core["e"]) / diag["droplet_volume"] if core["e"] is not None else None,
        "core_content": core,
        "mean_e_reason": core.get("e_reason"),
        "influx_A": diag["influx_A"],
        "dolfinx_version": DOLFINX_VERSION,
        "case": {k: v for k, v in case.to_dict().items() if k != "params"},
    }


def core_content(diag, centre, profile, d, comm) -> dict[str, Any]:
    """What the core a graded mesh leaves out (r < r_min) holds: A and, for the
    linear law, e from the flux into it (Functionals.diagnostics); for the
    quadratic law e from the centre's power law e ~ e(r_min) (r / r_min)^p,
    |core| d / (p + d), where the fitted p is above -d, e(r_min) |core| where
    no power law is resolved (e regular), else None with 'e_reason' (a point
    mass of e, whose quadratic relaxation has no meaning, and no mean_e)."""
    core = dict(diag["core_content"])
    if core["e"] is None:
        value, why = None, None
        if comm.rank == 0:
            p = centre.get("e_exponent")
            if p is not None and np.isfinite(p) and p > -d:
                value = float(profile["e"][0] * core["volume"] * d / (p + d))
            elif p is None or not np.isfinite(p):  # no power law resolved: e is regular there
                value = float(profile["e"][0] * core["volume"])
            else:
                why = (f"the quadratic law's e ~ r^{p:.3g} at the centre (p <= -{d}): a point mass of e, "
                       f"whose quadratic relaxation has no meaning")
        core["e"], core["e_reason"] = comm.bcast((value, why), root=0)
    return core


def failure_line(result) -> str | None:
    """The line a run that gave no answer prints (None for an answer)."""
    if result.status in NO_ANSWER:
        why = f" - why: {diagnosis_in_words(result.diagnosis)}" if result.diagnosis else ""
        return f"{result.status.upper().replace('_', ' ')} ({result.strategy}): {result.message}{why}"
    return None


def centre_power_law(centre, digits=3) -> str:
    """'A ~ r^p' of a singular centre: the exponent fitted to the profile, else the centre's
    law's (a 2D mesh samples too few radii to fit one)."""
    fitted, law = centre.get("A_exponent"), centre.get("A_exponent_predicted")
    if fitted is not None and np.isfinite(fitted):
        return f"A ~ r^{fitted:.{digits}g}"
    if law is not None and np.isfinite(law):
        return f"A ~ r^{law:.{digits}g} (the centre's law; not fitted)"
    return "A unbounded (no exponent fitted)"


def run_in_words(summary, folder) -> str:
    """The answer of a run (summary.json's dict) in one line."""
    status = summary.get("status")
    name = get_geometry(summary["geometry"]).coordinate_field or "r" if "geometry" in summary else "r"
    peak = f"peak A = {summary.get('peak_A', float('nan')):.4g} at {name} = {summary.get('peak_r', float('nan')):.3f}"
    files = f" - {folder}: open paraview.xdmf in ParaView" if folder else ""
    centre = summary.get("centre") or {}
    if centre.get("singular"):  # the largest value the profile resolves, and the power law below it
        peak = (f"singular at the centre: {centre_power_law(centre)} (resolved to {name} = "
                f"{centre['resolved_to']:.2g}); largest resolved A = {summary.get('peak_A', float('nan')):.4g} at "
                f"{name} = {summary.get('peak_r', float('nan')):.3g}")
    if status == "steady":
        stab = summary.get("stability") or {}
        stable = ("linearly stable" if stab.get("stable") else "linearly UNSTABLE") if stab.get("computed") else ""
        what = ", ".join(x for x in (f"residual {summary.get('residual', float('nan')):.1g}", stable) if x)
        return f"steady state ({summary.get('solver')}): {peak} ({what}){files}"
    if status == "completed":
        error = (summary.get("checks") or {}).get("time_error", {}).get("value")
        bound = f", time error estimate {error:.2g}" if error is not None else ""
        t_end = summary.get("t_end", float("nan"))
        return f"completed at T = {t_end:.6g} ({summary.get('solver')}): {peak}{bound}{files}"
    failed = ", ".join(summary.get("failed_checks") or [])
    why = f"; {diagnosis_in_words(summary['diagnosis'])}" if summary.get("diagnosis") else ""
    return (f"no answer: {str(status).replace('_', ' ')}" + (f" (failed checks: {failed})" if failed else "")
            + f"{why}; the state is kept for inspection{files}")
