"""What a run reports: the summary.json contract, the profile along a radius
(profile.csv), and the answer in words (the last line of every run)."""

import numpy as np

from .compat import DOLFINX_VERSION
from .evaluation import evaluate, global_extremum
from .geometry import get_geometry


def profile_columns(model, samples=201):
    """r, A, e, V and the stresses along a radius, sorted by r (rank 0; the
    geometry decides where it samples), V the component along it."""
    stresses = model.functionals.stress_fields()
    V = model.velocity_in_Q()
    return model.geometry.profile({"A": model.A, "e": model.e, "V": V, **stresses}, samples)


def summarize(model, case, result, dt):
    """The summary.json contract: parameters, sizes, run facts (Result.facts())
    and profile facts (collective)."""
    geometry = model.geometry
    diag = model.functionals.diagnostics()
    peak_A, peak_x = global_extremum(model.A, "max")
    min_A, _ = global_extremum(model.A, "min")
    max_e, _ = global_extremum(model.e, "max")
    dofs = model.num_dofs
    return {
        "params": case.params.as_dict(),
        "geometry": geometry.name,
        "dimension": geometry.dim,
        "radial": geometry.radial,
        "cells": case.cells,
        "degree": model.degree,
        "vdegree": model.vdegree,
        "dofs": sum(dofs.values()),
        "dofs_per_field": dofs,
        "ranks": model.comm.size,
        "dt": dt,
        **result.facts(),
        "steady_tol": result.tolerance if case.steady else None,
        "peak_r": float(geometry.distance_from_centre(np.asarray(peak_x)[None, :])[0]),
        "peak_A": peak_A,
        "center_A": float(evaluate({"A": model.A}, geometry.centre_point[None, :])["A"][0, 0]),
        "min_A": min_A,
        "max_e": max_e,
        "mass": diag["mass"],
        "volume": diag["volume"],
        "mean_A": diag["mean_A"],
        "mean_e": diag["mean_e"],
        "influx_A": diag["influx_A"],
        "dolfinx_version": DOLFINX_VERSION,
        "case": {k: v for k, v in case.to_dict().items() if k != "params"},
    }


def failure_line(result):
    """The line a run that gave no answer prints (None for an answer)."""
    if result.status in ("not_steady", "diverged", "unresolved"):
        return f"{result.status.upper().replace('_', ' ')} ({result.strategy}): {result.message}"
    return None


def in_words(summary, folder):
    """The answer of a run (summary.json's dict) in one line."""
    status = summary.get("status")
    name = get_geometry(summary["geometry"]).coordinate_field or "r" if "geometry" in summary else "r"
    peak = f"peak A = {summary.get('peak_A', float('nan')):.4g} at {name} = {summary.get('peak_r', float('nan')):.3f}"
    files = f" - {folder}: open paraview.xdmf in ParaView" if folder else ""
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
    return (f"no answer: {str(status).replace('_', ' ')}" + (f" (failed checks: {failed})" if failed else "")
            + f"; the state is kept for inspection{files}")
