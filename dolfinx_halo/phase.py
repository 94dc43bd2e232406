"""Phase diagrams: the location of the maximum of A over a (Gamma, V0) grid,
one panel per alpha (the paper's Fig. 3), from certified steady states."""

import os
from dataclasses import asdict, replace

import numpy as np
from mpi4py import MPI

from .exact import location_alpha0
from .output import write_csv, write_json
from .sweep import LOCATIONS, grid, sweep

CODES = {name: i for i, name in enumerate(LOCATIONS)} | {"not steady": -1}


def run_phase(case, out, alphas, gammas, v0s, points=(), comm=None, log=print, max_steps=20_000):
    """Sweep every (alpha, Gamma, V0) from ``case`` (geometry, cells, cfl, tol,
    T_max, other parameters); write phase.csv, summary.json and phase.png into
    ``out``; return the summary."""
    comm = comm or MPI.COMM_WORLD
    if comm.rank == 0:
        os.makedirs(out, exist_ok=True)
    geometry = case.geometry_object()
    d = geometry.dim
    params = [p for a in alphas for p in grid(replace(case.params, alpha=float(a)), Gamma=gammas, V0=v0s)]
    log(f"phase: {len(params)} steady states on {comm.size} rank(s), {case.geometry}, {case.cells} cells")
    options = {"cfl": case.cfl or 16.0, "tol": case.tol, "T_max": case.T_max, "max_steps": max_steps}
    results = sweep(geometry, case.cells, params, comm=comm, log=log, **options)
    columns = {k: np.array([r.params[k] for r in results]) for k in ("alpha", "Gamma", "V0")}
    for key in ("peak_r", "peak_A", "centre_A", "rate_A", "rate_e", "t_end", "steps", "wall_s"):
        columns[key] = np.array([getattr(r, key) for r in results], dtype=float)
    columns["location"] = np.array([CODES[r.location] for r in results], dtype=float)
    summary = {"geometry": case.geometry, "cells": case.cells, "tol": case.tol, "T_max": case.T_max,
               "max_steps": max_steps,
               "ranks": comm.size, "points": len(results), "location_codes": CODES,
               "wall_s_total": float(columns["wall_s"].sum()), "panels": {}}
    for a in alphas:
        mine = [r for r in results if r.params["alpha"] == float(a)]
        panel = {name: sum(r.location == name for r in mine) for name in CODES}
        if float(a) == 0.0:
            exact = [location_alpha0(r.params["Gamma"], r.params["V0"], d) for r in mine]
            agree = [r.location == x for r, x in zip(mine, exact) if r.steady]
            panel["agree_with_exact"] = int(sum(agree))
            panel["certified"] = len(agree)
        shell = [r for r in mine if r.location == "shell"]
        if shell:
            panel["shell_Gamma_range"] = [min(r.params["Gamma"] for r in shell), max(r.params["Gamma"] for r in shell)]
            panel["shell_V0_over_Gamma_min"] = min(r.params["V0"] / r.params["Gamma"] for r in shell)
        summary["panels"][f"{float(a):g}"] = panel
    marked = {}
    if points:
        extra = sweep(geometry, case.cells,
                      [replace(case.params, alpha=a, Gamma=G, V0=V) for _, a, G, V in points],
                      comm=comm, **options)
        marked = {label: asdict(r) for (label, *_), r in zip(points, extra)}
        summary["marked_points"] = {k: {key: v[key] for key in ("params", "location", "peak_r", "peak_A", "steady")}
                                    for k, v in marked.items()}
    write_csv(os.path.join(out, "phase.csv"), columns, comm)
    write_json(os.path.join(out, "summary.json"), summary, comm)
    if comm.rank == 0:
        from .plotting import plot_phase

        plot_phase(columns, alphas, gammas, v0s, points, marked, d, os.path.join(out, "phase.png"),
                   f"{case.geometry}, {case.cells} cells, M = {case.params.M:g}, B = {case.params.B:g}")
    comm.barrier()
    return summary
