"""demo_merge's runs dealt to groups of MPI ranks (the costliest first), gathered, summarized
and written (summary.json)."""

import os
from typing import Any

from mpi4py import MPI

from ...case import Case
from ...io import progress
from ...io.files import write_json
from ...schedule import split_groups
from ...solvers import SolverError
from .families import RESOLUTIONS, centre_family, family, relax_run
from .run import small_case, small_state
from .summary import merge_in_words, summarize_families

#: a run on p ranks is p^SCALING times faster (strong scaling 1 -> 2 ranks on the 128-cell square: 1.65x)
SCALING = 0.72


def merge_scene(case, out, comm=MPI.COMM_WORLD, log=print) -> dict[str, Any]:
    """demo_merge: both families, their extrapolations and error bars, summary.json."""
    jobs = family(case)
    finest = f"relax_{case.cells * max(RESOLUTIONS)}"
    smalls: dict[str, Case] = {}  # every initial state once, on all ranks (then cached)
    for job in jobs:
        smalls.setdefault(repr(small_case(job[2])), job[2])
    for job_case in smalls.values():
        small_state(job_case, out, comm, log)
    group, picked = split_groups([job[3] for job in jobs], comm, SCALING)  # costly runs share a mesh
    mine = [jobs[i] for i in picked]
    said = progress.verbosity()
    if comm.rank != 0:  # one rank's progress lines only
        progress.configure(0)
    rows = []
    for name, kind, job_case, _ in mine:
        try:  # a failed run is reported, and the other groups are not left waiting for this one
            if kind == "relax":
                rows.append(relax_run(name, job_case, out, group, log, name == finest, case.cells))
            else:
                rows += centre_family(job_case, out, group, log)
        except (SolverError, RuntimeError, ValueError) as err:
            rows.append({"name": name, "cells": job_case.cells, "rtol": job_case.rtol, "level": -1, "value": None,
                         "ridge_count": None, "status": "diverged", "error": str(err)[:300], "wall_s": None,
                         "unknowns": None, "summary": None, "steady": None})
    progress.configure(said)
    rows = [r for part in comm.allgather(rows if group.rank == 0 else []) for r in part]
    group.Free()
    summary = summarize_families(case, rows)
    summary["ranks"] = comm.size
    summary["frames"] = sorted(f for f in os.listdir(out) if f.endswith(".png")) if comm.rank == 0 else None
    write_json(os.path.join(out, "summary.json"), summary, comm)
    log(f"demo_merge: {merge_in_words(summary)}")
    return summary
