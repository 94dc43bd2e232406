"""The merge case of the bench: demo_merge's merge time against its dT -> 0
extrapolation (BDF2 over the largest step and over rtol, backward Euler over
dT) and over h."""

import os
import time
from dataclasses import replace

import numpy as np

from ...convergence import richardson
from ..merge import MERGE_CASE, QUICK_MERGE, merge_run

#: BDF2 at MERGE_RTOL with steps of at most MERGE_STEPS (the quick run: all but the last),
#: backward Euler at Courant numbers MERGE_CFL, and in the full run BDF2 at MERGE_RTOLS alone
#: and demo_merge's own settings at MERGE_H_CELLS
MERGE_RTOL, MERGE_STEPS = 1e-3, (0.16, 0.08, 0.04, 0.02)
MERGE_CFL = (1.0, 0.5, 0.25)
MERGE_RTOLS = (8e-3, 1e-3, 1.25e-4)
MERGE_CELLS, QUICK_MERGE_CELLS = 64, 16
MERGE_H_CELLS = (16, 32, 64)


def merge_rows(out, quick, comm, log):
    """demo_merge's merge time over the largest BDF2 step (rtol MERGE_RTOL),
    over dT of backward Euler and, in the full run, over rtol alone and over
    h; each series against its own Richardson extrapolation (the observed
    order of its three finest members)."""
    base = replace(MERGE_CASE, **(QUICK_MERGE if quick else {}))
    cells = QUICK_MERGE_CELLS if quick else MERGE_CELLS
    model = None

    def one(series, case, label, dt=""):
        nonlocal model
        start = time.perf_counter()
        folder = os.path.join(out, "runs", f"merge_{case.cells}_{len(rows)}")
        reuse = model if model is not None and model.cells == case.cells else None
        monitor, result = merge_run(case, folder, comm, log=lambda *a: None, model=reuse, stop_after=0.0)
        model, summary = result.model, result.summary
        row = {"case": f"merge {case.cells}" if series != "h" else "merge h", "method": label,
               "cells": case.cells, "dt": dt, "wall_s": time.perf_counter() - start,
               "solve_s": summary["solve_wall_s"], "value": monitor.merge_time, "series": series,
               "status": summary["status"], "failed_checks": summary["failed_checks"]}
        log(f"bench: {row['case']:9s} {label:30s} merge time {monitor.merge_time}  ({row['wall_s']:.1f} s, "
            f"{summary['status']})")
        rows.append(row)

    rows = []
    for h in MERGE_STEPS[:-1] if quick else MERGE_STEPS:
        one("max step", replace(base, cells=cells, rtol=MERGE_RTOL, dt=h), f"bdf2 rtol {MERGE_RTOL:g} dT<={h:g}",
            f"<= {h:g}")
    for f in MERGE_CFL:
        one("backward Euler", replace(base, cells=cells, rtol=None, dt=None, cfl=f), f"backward Euler cfl {f:g}",
            f"{f:g} h/V0")
    if not quick:
        for r in MERGE_RTOLS:
            one("rtol", replace(base, cells=cells, rtol=r, dt=None), f"bdf2 rtol {r:g}")
        for n in MERGE_H_CELLS:
            one("h", replace(base, cells=n), f"bdf2 rtol {base.rtol:g} dT<={base.dt:g}")
    limits = {}
    for name in dict.fromkeys(r["series"] for r in rows):
        mine = [r for r in rows if r["series"] == name]
        backed = [r["value"] if r["status"] == "completed" else None for r in mine]  # every check passed
        limit, order = richardson(backed, 8.0 if name == "rtol" else 2.0)
        limits[name] = {"extrapolated": limit, "observed_order": order, "values": [r["value"] for r in mine],
                        "refinement": {"rtol": "rtol / 8", "h": "h / 2"}.get(name, "dT / 2")}
        for r in mine:
            r["error"] = abs(r["value"] - limit) / abs(limit) if limit and r["value"] is not None else np.nan
            r["order"] = order
    return rows, limits
