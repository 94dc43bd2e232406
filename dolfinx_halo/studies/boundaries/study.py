"""One alpha's boundaries traced in the box and written (boundaries.csv, summary.json,
boundaries.png), and how far their points move on finer cells."""

import os
import time
from typing import Any

import numpy as np
from mpi4py import MPI

from ...io.files import write_csv, write_json
from ...schedule import map_jobs
from ..arclength import crosses, secant_root
from .classes import TESTS, settled_value
from .solver import Solver
from .tracing import brackets, coarse_map, trace_boundary

#: the continuation box (Gamma, V0) and the coarse grid's points per axis
BOX = ((0.1, 10.0), (0.03, 10.0))
GRID = 8


def run_boundaries(geometry, cells, base, out, box=BOX, n=GRID, finer=None, comm=MPI.COMM_WORLD,
                   log=print) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """Trace every boundary of one alpha (``base``'s) in the box; write boundaries.csv,
    summary.json and boundaries.png into ``out``; return (summary, rows). ``finer``: the
    cells on which every point is located again (summary 'convergence')."""
    wall0 = time.perf_counter()
    solver = Solver(geometry, cells, base)
    grid, lg, lv = coarse_map(solver, box, n, comm)
    todo = [(test, br) for test in TESTS for br in brackets(grid, lg, lv, test)]
    curves = []
    while todo:  # a round: one bracket of each test function (one curve each, as a rule), each a job
        picked = [next(item for item in todo if item[0] == test) for test in TESTS if any(t == test for t, _ in todo)]
        traced = map_jobs(lambda item: trace_boundary(solver, *item, box), picked, comm)  # type: ignore[call-arg]
        curves += [(item[0], c) for item, c in zip(picked, traced) if c]
        todo = [(test, br) for test, br in todo if not any(br is b for _, b in picked)
                and not any(t == test and crosses(c["points"], br[0], br[1]) for t, c in curves)]
    every = [{**row, "curve": k} for k, (_, c) in enumerate(curves) for row in c["rows"]]
    rows = [row for row in every if row["confirmed"]]  # an unconfirmed point is not a boundary point
    keys = ("curve", "boundary", "test", "Gamma", "V0", "peak_A", "peak_r",
                                                          "growth", "growth_coarse", "kappa", "centre", "edge", "class_minus",
                                                          "class_plus", "confirmed", "cells", "normal_Gamma", "normal_V0", "shift")
    solves = comm.allreduce(solver.solves, op=MPI.SUM)
    summary = {"geometry": geometry.name, "alpha": base.alpha, "cells": cells, "box": box, "grid": n,
               "curves": [{"test": t, "ends": c["ends"], "points": len(c["rows"]),
                           "boundaries": sorted({r["boundary"] for r in c["rows"]}),
                           "confirmed": sum(r["confirmed"] for r in c["rows"])} for t, c in curves],
               "stability_survey": _survey(grid), "points": len(rows), "unconfirmed": {f"Gamma={r['Gamma']:.5g},V0={r['V0']:.5g}":
                                                    f"{r['class_minus']} | {r['class_plus']}"
                                                    for r in every if not r["confirmed"]},
               "solves": solves, "ranks": comm.size, "convergence": None}
    if finer:
        summary["convergence"] = convergence(geometry, finer, base, rows, comm)
    for row in every:
        del row["seed"]  # the states served their jobs
    summary["wall_s"] = time.perf_counter() - wall0
    if comm.rank == 0:
        os.makedirs(out, exist_ok=True)
    columns = {key: [row.get(key, float("nan")) for row in rows] for key in keys}
    write_csv(os.path.join(out, "boundaries.csv"), columns, comm)
    write_json(os.path.join(out, "summary.json"), summary, comm)
    if comm.rank == 0:
        from ...io.plotting import plot_boundaries

        plot_boundaries(grid, lg, lv, curves, os.path.join(out, "boundaries.png"),
                        f"{geometry.name}, alpha = {base.alpha:g}, {cells} cells")
    moved = summary["convergence"]
    log(f"boundaries: {len(curves)} curve(s), {len(rows)} confirmed points ({len(every) - len(rows)} not), "
        f"{solves} steady solves, {summary['wall_s']:.1f} s; "
        + (f"the points move by at most {moved['max_shift']:.2g} (ln Gamma, ln V0) from {cells} to {finer} cells"
           if moved and moved["max_shift"] is not None else "convergence not checked (--convergence 0)"))
    return summary, rows


def _survey(grid):
    """The coarse map's growth rates: how many were computed and settled (:func:`.classes.settled_value`), the
    largest, the unstable nodes, and the unsettled ones (no evidence of a fold or a Hopf)."""
    states = [f for f in grid.values() if f is not None]
    settled = [f for f in states if settled_value(f, "growth") is not None]
    return {"nodes": len(grid), "steady": len(states), "growth_settled": len(settled),
            "max_growth": max((f["growth"] for f in settled), default=None),
            "unstable": [f"Gamma={f['Gamma']:.4g},V0={f['V0']:.4g}: {f['growth_coarse']:.3g} / {f['growth']:.3g}"
                         for f in settled if f["growth"] > 0],
            "unsettled": [f"Gamma={f['Gamma']:.4g},V0={f['V0']:.4g}: {f['growth_coarse']:.3g} / {f['growth']:.3g}"
                          for f in states if settled_value(f, "growth") is None]}


def convergence(geometry, cells, base, rows, comm) -> dict[str, Any]:
    """How far the boundary points move on ``cells`` cells: each point located again
    along its curve's normal (secant from the point, from its own state; each point a job of the scheduler);
    the shift in ln Gamma, ln V0 (a relative distance), also each row's 'shift'."""
    solver = Solver(geometry, cells, base)

    def shift(row) -> float:
        x = np.log([row["Gamma"], row["V0"]])
        normal = np.array([row["normal_Gamma"], row["normal_V0"]])
        solver.seed([row["seed"]])
        g = solver.g(row["test"])
        s, _ = secant_root(lambda s: g(x + s * normal), 0.0, 1e-4)
        return float("nan") if s is None else abs(s)
    moved = np.array(map_jobs(shift, rows, comm), dtype=float)
    for row, s in zip(rows, moved):
        row["shift"] = float(s)
    return {"cells": cells, "max_shift": float(np.nanmax(moved)) if len(moved) else None,
            "median_shift": float(np.nanmedian(moved)) if len(moved) else None,
            "not_located": int(np.sum(~np.isfinite(moved)))}
