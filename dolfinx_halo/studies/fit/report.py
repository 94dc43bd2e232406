"""The files of a fit: fit.json (estimates, errors, covariance, verdicts, the
starts), fitted.csv (data, model and residual at every point), fit.png (the
data and the fitted profiles, the residuals below) and case.json (the first
droplet's fitted case, re-runnable with ``solve --config``)."""

import math
import os
from dataclasses import replace
from typing import Any

import numpy as np

from ...compat import DOLFINX_VERSION
from ...io.files import write_csv, write_json
from .statistics import verdict


def summary(result, bootstrap=None) -> dict[str, Any]:
    """fit.json's dict of a FitResult."""
    problem, stats = result.problem, result.stats
    names = problem.names
    rse = stats["relative_standard_errors"]
    states = problem.state(result.theta)
    residuals = problem.residuals(result.theta)
    drops, start = [], 0
    for k, (p, params, s) in enumerate(zip(problem.profiles, result.params, result.scales)):
        n = len(p.R)
        r = residuals[start:start + n]
        start += n
        drops.append({"name": p.name, "radius_um": p.radius_um, "points": n, "V0": params.V0, "scale": s,
                      "scale_relative_standard_error": rse[f"scale_{k}"],
                      "residual_rms": float(np.sqrt(np.mean(r ** 2))),
                      "peak_A": states[k][2].get("peak_A"), "peak_r": states[k][2].get("peak_r")})
    radius = problem.profiles[0].radius_um
    out = {"geometry": problem.case.geometry, "cells": problem.cells, "fitted": names,
           "fixed": {n: v for n, v in problem.base.as_dict().items() if n not in names},
           "estimates": result.estimates, "standard_errors": result.standard_errors,
           "relative_standard_errors": {n: rse[n] for n in names},
           "verdicts": {n: verdict(result.spreads[n]) for n in names},
           "profile_intervals": result.intervals, "spreads": result.spreads,
           "words": result.words, "labels": stats["labels"], "covariance": stats["covariance"],
           "correlation": stats["correlation"], "singular_values": stats["singular_values"],
           "combinations": stats["combinations"], "sigma": stats["sigma"], "dof": stats["dof"],
           "residual_norm": float(np.linalg.norm(residuals)), "droplets": drops,
           "starts": [{"start": _values(problem, r["start"]), "end": _values(problem, r["theta"]),
                       "cost": r["cost"], "evaluations": r["nfev"], "same_minimum": r["same_minimum"],
                       "message": r["message"]} for r in result.runs],
           "grid": {"points": len(result.grid), "without_steady_state": sum(c is None for _, c in result.grid)},
           "steady_solves": problem.solves, "wall_s": result.wall_s, "dolfinx_version": DOLFINX_VERSION}
    if radius is not None and "V0" in names:  # V0 = v0 / (lambda r0): the droplets share v0 / lambda
        out["v0_over_lambda_um"] = result.estimates["V0"] * radius
        out["v0_over_lambda_um_standard_error"] = result.standard_errors["V0"] * radius
    if bootstrap is not None:
        out["bootstrap"] = bootstrap
    return out


def _values(problem, theta):
    values = {n: float(math.exp(t)) for n, t in zip(problem.names, theta)}
    values.update({f"scale_{k}": float(s) for k, s in enumerate(problem.scales(theta))})
    return values


def write(result, out, comm, bootstrap=None) -> dict[str, Any]:
    """Write fit.json, fitted.csv, fit.png and case.json into ``out``; returns fit.json's dict."""
    data = summary(result, bootstrap)
    problem = result.problem
    if comm.rank == 0:
        os.makedirs(out, exist_ok=True)
    write_json(os.path.join(out, "fit.json"), data, comm)
    states = problem.state(result.theta)
    columns: dict[str, list] = {"droplet": [], "R": [], "intensity": [], "weight": [], "model": [], "residual": []}
    for k, (p, (A, _, _), s) in enumerate(zip(problem.profiles, states, result.scales)):
        columns["droplet"] += [k] * len(p.R)
        columns["R"] += list(p.R)
        columns["intensity"] += list(p.intensity)
        columns["weight"] += list(p.weight)
        columns["model"] += list(s * A)
        columns["residual"] += list(p.intensity - s * A)
    write_csv(os.path.join(out, "fitted.csv"), columns, comm)
    case = replace(problem.case, params=result.params[0], stability=True, refine=None, diagnose=True)
    write_json(os.path.join(out, "case.json"), case.to_dict(), comm)
    if comm.rank == 0:
        plot(result, os.path.join(out, "fit.png"))
    comm.barrier()
    return data


def plot(result, path) -> None:
    """The data and the fitted profiles (top), the residuals (bottom)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    problem = result.problem
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(6.4, 6.0), sharex=True, height_ratios=(3, 1.3))
    for k, (p, model, s) in enumerate(zip(problem.profiles, problem.models, result.scales)):
        colour = f"C{k}"
        x = model.Q.tabulate_dof_coordinates()[:, 0]
        order = np.argsort(x)
        label = p.name + (f" ({p.radius_um:g} um)" if p.radius_um else "")
        top.plot(p.R, p.intensity, "o", ms=3, color=colour, label=label)
        top.plot(x[order], s * model.A.x.array[order], "-", color=colour, lw=1.2)
        A = problem.state(result.theta)[k][0]
        bottom.plot(p.R, p.intensity - s * A, "o", ms=3, color=colour)
    bottom.axhline(0.0, color="0.5", lw=0.8)
    top.set_ylabel("intensity (data), s A (fit)")
    bottom.set_ylabel("residual")
    bottom.set_xlabel("R (droplet radii)")
    top.set_title(", ".join(f"{n} = {v:.3g}" for n, v in result.estimates.items()), fontsize=9)
    top.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
