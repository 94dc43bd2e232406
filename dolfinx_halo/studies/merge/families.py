"""The merge scene's two families of runs: the relaxation runs on uniform meshes of cells, 2 cells
and 4 cells (and the middle one again at a looser rtol: the time bar), and the centre-event runs on
meshes graded toward the centre (with their time and far-field bars). See the package's docstring."""

import os
from dataclasses import replace
from typing import Any

import numpy as np

from ...case import Case
from ...driver.refinement import graded
from ...io import progress
from ...io.frames import FrameWriter
from ... import simulation  # simulation.run: the name run is this package's module .run
from .droplets import rtol_factor
from .run import merge_run

#: the relaxation family: cells times these; its time bar: the middle one at rtol times RTOL_FACTOR
RESOLUTIONS = (1, 2, 4)
#: the centre-event family: the indicator's threshold, the levels, the smallest cell of the finest,
#: the largest step (the event is a value at one point, which the L1 error control does not see:
#: without a cap the event moved by 0.2 % with rtol), the end (the event is near T = 6) and how long
#: a run goes on after its event; its time bar: the finest level again at rtol times RTOL_FACTOR
THETA, CENTRE_LEVELS, CENTRE_H_MIN, CENTRE_STEP, CENTRE_T, CENTRE_AFTER = 0.25, 3, 1.0 / 16384, 0.04, 9.0, 0.1
FRAMES = (0.0, 0.5, 1.0, 2.0, 4.0, 6.0)


def family(case) -> list[tuple[str, str, Case, float]]:
    """The runs of the scene: (name, kind, case, relative cost), the costliest first."""
    jobs: list = [(f"relax_{case.cells * k}", "relax", replace(case, cells=case.cells * k), k ** 2 * k)
            for k in RESOLUTIONS]
    middle = RESOLUTIONS[len(RESOLUTIONS) // 2]
    jobs.append(("time_bar", "relax", replace(case, cells=case.cells * middle, rtol=case.rtol * rtol_factor(case)),
                 0.6 * middle ** 3))
    jobs.append(("centre", "centre", replace(case, dt=CENTRE_STEP, T=CENTRE_T, output_interval=CENTRE_T),
                 10.0 * (CENTRE_LEVELS + 1)))
    return sorted(jobs, key=lambda j: -j[3])


def relax_run(name, case, out, comm, log, finest, coarsest) -> dict[str, Any]:
    """One relaxation run on the family's mesh of its cells (``coarsest``: the family's first's;
    Geometry.family_mesh), the finest writing the scene's files (fields, frames, steady/)."""
    mesh = case.geometry_object().family_mesh(comm, coarsest, int(round(np.log2(case.cells / coarsest))))
    folder = out if finest else os.path.join(out, "runs", name)
    frames = [FrameWriter(folder, FRAMES, title="demo_merge: A")] if finest else []
    steady_frames = [FrameWriter(os.path.join(folder, "steady"), title="demo_merge: merged steady A",
                                 at_start=False, final_name="A_steady.png")] if finest else []
    m = merge_run(case, folder, comm, log, mesh=mesh, observers=frames, steady_observers=steady_frames)
    return {"name": name, "cells": case.cells, "rtol": case.rtol, "value": m.relaxation_time,
            "ridge_count": m.ridge_merge_time, "status": m.status, "steady_status": m.steady_status,
            "wall_s": m.transient.summary["wall_s"], "unknowns": m.unknowns,
            "summary": m.transient.summary if finest else None,
            "steady": m.steady.summary if finest else None}


def _graded_levels(steady, cells, doublings, comm, h_min):
    """Models on meshes graded toward the centre from the merged state on the family's mesh
    of ``cells`` * 2^``doublings`` (Geometry.family_mesh), down to a smallest cell near ``h_min``."""
    quiet = lambda *a, **k: None  # noqa: E731
    mesh = steady.geometry_object().family_mesh(comm, cells, doublings)
    steady = replace(steady, cells=cells * 2 ** doublings)
    with progress.silenced():
        base = simulation.run(steady, comm=comm, log=quiet, mesh=mesh).model
        levels = max(0, int(np.ceil(np.log2(base.h_min() / h_min - 1e-9))))  # a gmsh mesh's centre cells are finer
        return graded(base, levels, THETA, lambda m: simulation.run(steady, comm=comm, log=quiet, model=m))


def centre_family(case, out, comm, log) -> list[dict[str, Any]]:
    """The centre-event family on meshes graded toward the centre by the merged state, its
    time bar, and its far-field bar: the finest level's run again on levels graded from the
    family's mesh of twice the cells (the levels refine the centre only)."""
    steady = replace(case, T=None, rtol=None, dt=None, steady=True, stability=False, refine="off", diagnose=False,
                     output_interval=None, checkpoint_interval=None)  # the merged halo: the domain's steady state
    models = _graded_levels(steady, case.cells, 0, comm, CENTRE_H_MIN)
    far = _graded_levels(steady, case.cells, 1, comm, models[-1].h_min())
    rows = []
    runs = [(f"centre_level{level}", level, case, models[level]) for level in
            range(len(models) - CENTRE_LEVELS, len(models))]
    level = len(models) - 1
    runs.append((f"centre_level{level}_time_bar", level, replace(case, rtol=case.rtol * rtol_factor(case)),
                 models[level]))
    runs.append((f"centre_level{level}_far_field", level, replace(case, cells=2 * case.cells), far[-1]))
    for name, level, run_case, model in runs:
        m = merge_run(run_case, os.path.join(out, "runs", name), comm, log, mesh=model.mesh, stop_after=CENTRE_AFTER)
        rows.append({"name": name, "level": level, "rtol": run_case.rtol, "h_min": m.h_min, "value": m.centre_event,
                     "ridge_count": m.ridge_merge_time, "status": m.status, "unknowns": m.unknowns,
                     "wall_s": m.transient.summary["wall_s"]})
    return rows
