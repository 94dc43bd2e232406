"""The merge cases of the bench: demo_merge's merge time (the relaxation time,
dolfinx_halo.studies.merge) over h, over BDF2's rtol and over backward Euler's
dT, each against its own Richardson extrapolation; and, in the full run, the
centre event over the levels of the graded meshes."""

import os
import time
from dataclasses import replace
from typing import Any

import numpy as np

from ...convergence import backed, richardson
from ..merge import MERGE_CASE, QUICK_MERGE, RESOLUTIONS, merge_run

#: BDF2 over rtol (ratio RTOL_RATIO), backward Euler over the Courant number, at the series' cells
MERGE_RTOLS, RTOL_RATIO = (1e-3, 1.25e-4, 1.5625e-5), 8.0
MERGE_CFL = (1.0, 0.5, 0.25)


def merge_rows(out, quick, comm, log) -> tuple[list[dict[str, Any]], dict[str, dict[str, Any]]]:
    """Rows of the merge series and their limits {series: {extrapolated, observed_order, ...}}."""
    base = replace(MERGE_CASE, **(QUICK_MERGE if quick else {}))
    rows: list[dict[str, Any]] = []

    def one(series, case, label, dt="") -> None:
        start = time.perf_counter()
        folder = os.path.join(out, "runs", f"merge_{len(rows)}")
        m = merge_run(case, folder, comm, log=lambda *a: None)
        row = {"case": f"merge {series}", "method": label, "cells": case.cells, "dt": dt,
               "wall_s": time.perf_counter() - start, "solve_s": m.transient.summary["solve_wall_s"],
               "value": m.relaxation_time, "series": series, "status": m.status,
               "failed_checks": m.transient.failed_checks}
        log(f"bench: {row['case']:16s} {label:28s} merge time {m.relaxation_time}  ({row['wall_s']:.1f} s, "
            f"{m.status})")
        rows.append(row)

    for k in RESOLUTIONS:
        one("h", replace(base, cells=base.cells * k), f"bdf2 rtol {base.rtol:g}")
    r: Any  # a tolerance, then a row
    for r in MERGE_RTOLS:
        one("rtol", replace(base, rtol=r), f"bdf2 rtol {r:g}")
    for f in MERGE_CFL:
        one("backward Euler", replace(base, rtol=None, dt=None, cfl=f), f"backward Euler cfl {f:g}", f"{f:g} h/V0")
    limits = {}
    for name in dict.fromkeys(r["series"] for r in rows):
        mine = [r for r in rows if r["series"] == name]
        limit, order = richardson(backed(mine), RTOL_RATIO if name == "rtol" else 2.0)  # every check passed
        limits[name] = {"extrapolated": limit, "observed_order": order, "values": [r["value"] for r in mine],
                        "refinement": {"rtol": f"rtol / {RTOL_RATIO:g}", "h": "h / 2"}.get(name, "dT / 2")}
        for r in mine:
            r["error"] = abs(r["value"] - limit) / abs(limit) if limit and r["value"] is not None else np.nan
            r["order"] = order
    return rows, limits
