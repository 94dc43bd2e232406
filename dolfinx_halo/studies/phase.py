"""Phase diagrams: the location of the maximum of A over a (Gamma, V0) grid,
one panel per alpha (the paper's Fig. 3), from steady states with their
linear stability.

The rows of each panel (one Gamma each) are dealt to the MPI ranks in turn
(row i to rank i mod size), and each rank visits its rows along a snake path
(V0 up, then down), so that each Newton solve continues from a converged
neighbour. Neighbouring rows cost about the same (refinement and failures
come in bands of Gamma/V0), so the ranks get equal shares; contiguous blocks
of rows were measured 119 s against ~25 s on the two ranks of the full
diagram."""

import os
from dataclasses import asdict, replace
from typing import Any

import numpy as np
from mpi4py import MPI

from ..driver.refinement import policy
from ..exact import location_alpha0
from ..io.files import write_csv, write_json
from .boundaries import run_boundaries
from .sweep import LOCATIONS, grid, sweep

CODES = {name: i for i, name in enumerate(LOCATIONS)} | {"not steady": -1, "unresolved": -2}


def run_phase(case, out, alphas, gammas, v0s, points=(), comm=None, log=print, max_steps=20_000,
              boundary_cells=None) -> dict[str, Any]:
    """Sweep every (alpha, Gamma, V0) from ``case`` (geometry, cells, solver,
    tolerances, other parameters); write phase.csv, summary.json and phase.png
    into ``out``; return the summary. With ``boundary_cells``, each panel's boundaries
    are also traced as curves in the grid's box (dolfinx_halo.studies.boundaries, on the
    graded mesh of that many cells, their convergence checked on twice as many:
    out/boundaries_alpha_A/) and drawn over it."""
    comm = comm or MPI.COMM_WORLD
    if comm.rank == 0:
        os.makedirs(out, exist_ok=True)
    geometry = case.geometry_object()
    d = geometry.dim
    params = [p for a in alphas for p in grid(replace(case.params, alpha=float(a)), Gamma=gammas, V0=v0s)]
    rows: list = [list(range(k * len(v0s), (k + 1) * len(v0s))) for k in range(len(alphas) * len(gammas))]
    solver = case.solver or "newton"
    log(f"phase: {len(params)} steady states ({solver}) on {comm.size} rank(s), {case.geometry}, "
        f"{case.cells} cells")
    each = replace(case, solver=solver, cfl=case.cfl or 16.0, max_steps=max_steps, steady=True, T=None,
                   refine=policy(case.refine, geometry, True), diagnose=True,
                   from_start=False)  # every point: a run of this
    results = sweep(each, params, comm=comm, log=log, chains=rows)  # each row (one Gamma, V0 rising) a path
    columns = {k: np.array([r.params[k] for r in results]) for k in ("alpha", "Gamma", "V0")}
    for key in ("peak_r", "peak_A", "centre_A", "min_A", "centre_exponent",
                "centre_exponent_predicted", "residual", "rate_A", "rate_e", "t_end",
                "steps", "max_growth", "wall_s"):
        columns[key] = np.array([getattr(r, key) for r in results], dtype=float)
    columns["location"] = np.array([CODES[r.location] for r in results], dtype=float)
    columns["stable"] = np.array([np.nan if r.stable is None else float(r.stable) for r in results])
    summary = {"geometry": case.geometry, "cells": case.cells, "solver": solver, "tol": case.tol,
               "newton_tol": case.newton_tol, "T_max": case.T_max, "max_steps": max_steps,
               "ranks": comm.size, "points": len(results), "location_codes": CODES,
               "wall_s_total": float(columns["wall_s"].sum()), "panels": {}}
    for a in alphas:
        summary["panels"][f"{float(a):g}"] = _panel(results, float(a), d, case.cells)
    marked = {}
    if points:
        extra = sweep(each, [replace(case.params, alpha=a, Gamma=G, V0=V) for _, a, G, V in points], comm=comm)
        marked = {label: asdict(r) for (label, *_), r in zip(points, extra)}
        summary["marked_points"] = {k: {key: v[key] for key in ("params", "location", "peak_r", "peak_A", "steady",
                                                                "stable", "max_growth")}
                                    for k, v in marked.items()}
    curves = {}
    if boundary_cells:
        box = ((float(min(gammas)), float(max(gammas))), (float(min(v0s)), float(max(v0s))))
        summary["boundaries"] = {}
        for a in alphas:
            traced, rows = run_boundaries(geometry.meshed("graded"), boundary_cells,
                                          replace(case.params, alpha=float(a)),
                                          os.path.join(out, f"boundaries_alpha_{float(a):g}"), box=box,
                                          finer=2 * boundary_cells, comm=comm, log=log)
            summary["boundaries"][f"{float(a):g}"] = {k: traced[k] for k in ("curves", "points", "unconfirmed",
                                                                              "convergence", "wall_s")}
            curves[float(a)] = [[(r["Gamma"], r["V0"]) for r in rows if r["curve"] == k]
                                for k in sorted({r["curve"] for r in rows})]
    write_csv(os.path.join(out, "phase.csv"), columns, comm)
    write_json(os.path.join(out, "summary.json"), summary, comm)
    if comm.rank == 0:
        from ..io.plotting import plot_phase

        plot_phase(columns, alphas, gammas, v0s, points, marked, d, os.path.join(out, "phase.png"), curves,
                   f"{case.geometry}, {case.cells} cells, M = {case.params.M:g}, B = {case.params.B:g}, "
                   f"{solver}")
    comm.barrier()
    return summary


def _panel(results, alpha, d, cells):
    """Counts of one panel: locations, stability, and the reasons of the points with no steady state."""
    mine = [r for r in results if r.params["alpha"] == alpha]
    panel = {name: sum(r.location == name for r in mine) for name in CODES}
    panel["unstable"] = sum(r.stable is False for r in mine)
    panel["oscillatory_unstable"] = sum(r.stable is False and bool(r.oscillatory) for r in mine)
    panel["stability_unknown"] = sum(r.steady and r.stable is None for r in mine)
    panel["not_steady_reasons"] = {f"Gamma={r.params['Gamma']:.4g},V0={r.params['V0']:.4g}":
                                   r.why or r.error or r.status for r in mine if r.location == "not steady"}
    panel["unresolved_checks"] = {f"Gamma={r.params['Gamma']:.4g},V0={r.params['V0']:.4g}":
                                  f"{', '.join(r.failed_checks)} at {r.cells} cells" + (f"; {r.why}" if r.why else "")
                                  for r in mine if r.location == "unresolved"}
    panel["diagnoses"] = {k: sum(r.diagnosis == k for r in mine if not r.steady)
                          for k in sorted({r.diagnosis for r in mine if r.diagnosis and not r.steady})}
    panel["found_by_probe"] = sum(bool(r.diagnosis) and r.steady for r in mine)
    panel["refined"] = sum(r.cells != cells and r.steady for r in mine)
    panel["max_cells"] = max(r.cells for r in mine)
    if alpha == 0.0:
        exact = [location_alpha0(r.params["Gamma"], r.params["V0"], d) for r in mine]
        agree = [r.location == x for r, x in zip(mine, exact) if r.steady]
        panel["agree_with_exact"] = int(sum(agree))
        panel["certified"] = len(agree)
    shell = [r for r in mine if r.location == "shell"]
    if shell:
        panel["shell_Gamma_range"] = [min(r.params["Gamma"] for r in shell), max(r.params["Gamma"] for r in shell)]
        panel["shell_V0_over_Gamma_min"] = min(r.params["V0"] / r.params["Gamma"] for r in shell)
    return panel
