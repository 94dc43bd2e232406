"""The merge of two halos (the paper's Fig. 6; the scene demo_merge), measured so
that its answer is the model's and not the mesh's.

Two copies of the steady halo of a square of edge 1/2 side by side in the unit
square merge into one. The merge is measured two ways (definitions:
:mod:`.observables`), each on a family of three resolutions whose Richardson
extrapolation gives the value and the space part of its error bar:

* merge_time, the relaxation time (the first T at which A is within 5 % of the
  merged steady state in L1), on uniform meshes of cells, 2 cells and 4 cells;
  the time part of its bar from the middle one again at RTOL_FACTOR x rtol;
* ridge_merge_time, the centre event (the middle ridge between the two halos'
  zero-density centres falling below 2 % of the largest A on the line), on
  meshes graded toward the centre by :func:`dolfinx_halo.driver.refinement.graded`
  (the cells where the merged state varies by more than THETA of itself refined,
  level after level): CENTRE_LEVELS consecutive levels ending at the level
  whose smallest cell is near CENTRE_H_MIN. On uniform meshes this event, and
  the paper's plain ridge count (which falls when the two zeros come within a
  cell of each other), move like ln(1/h): README, "The merge time".

The runs of the families are independent: they are dealt to groups of MPI
ranks, the longest first. The finest relaxation run writes the scene's own
files (fields, frames, steady/).
"""

import os
from dataclasses import replace
from typing import Any

import numpy as np
from mpi4py import MPI

from ...case import Case
from ...convergence import backed, richardson
from ...driver.refinement import graded
from ...io import progress
from ...io.files import write_json
from ...io.frames import FrameWriter
from ... import simulation  # simulation.run: the name run is this package's module .run
from ...parameters import Parameters
from ...schedule import split_groups
from ...solvers import SolverError
from .observables import CENTRE_LEVEL, RELAX_LEVEL
from .droplets import RTOL_FACTOR, round_overrides, rtol_factor, time_bar_scale  # noqa: F401
from .run import merge_run, small_case, small_state

MERGE_CASE = Case(
    geometry="quarter_square",  # the merge is mirror-symmetric: a quarter of the work (--geometry square: all of it)
    params=Parameters(alpha=0.1, Gamma=2.5, V0=1.0, M=0.0, B=0.0, nu=1.0),
    cells=32,  # the coarsest of the families: cells per unit length, a multiple of 4
    T=6.0,  # past the relaxation time, so that Newton from the end finds the merged state
    rtol=1e-4,  # adaptive BDF2 of the coupled system
    output_interval=0.25,
)
QUICK_MERGE: dict[str, Any] = {"cells": 16}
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


#: a run on p ranks is p^SCALING times faster (strong scaling 1 -> 2 ranks on the 128-cell square: 1.65x)
SCALING = 0.72


def _relax(name, case, out, comm, log, finest, coarsest):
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


def _centre(case, out, comm, log):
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
                rows.append(_relax(name, job_case, out, group, log, name == finest, case.cells))
            else:
                rows += _centre(job_case, out, group, log)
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


def _extrapolate(values, ratio=2.0):
    limit, order = richardson(values, ratio)
    finest = values[-1] if values else None
    return limit, order, (abs(limit - finest) if limit is not None and finest is not None else None)


def summarize_families(case, rows) -> dict[str, Any]:
    """summary.json: the finest relaxation run's summary with both families, their
    limits, observed orders and error bars (space, time, total)."""
    relax = sorted((r for r in rows if r["name"].startswith("relax")), key=lambda r: r["cells"])
    bar_run = next(r for r in rows if r["name"] == "time_bar")
    centre = sorted((r for r in rows if r["name"].startswith("centre")), key=lambda r: r["level"])
    limit, order, space = _extrapolate(backed(relax))
    same = next(r for r in relax if r["cells"] == bar_run["cells"])
    scale = time_bar_scale(rtol_factor(case))
    time_bar = (scale * abs(bar_run["value"] - same["value"]) if None not in (bar_run["value"], same["value"])
                and bar_run["status"] == "completed" else None)
    c_bar_run = next((r for r in centre if r["name"].endswith("_time_bar")), None)
    c_far_run = next((r for r in centre if r["name"].endswith("_far_field")), None)
    checks = [r for r in (c_bar_run, c_far_run) if r is not None]
    centre = [r for r in centre if r not in checks]
    c_backed = backed(centre)
    c_limit, c_order, c_space = _extrapolate(c_backed)
    c_far = (abs(c_far_run["value"] - centre[-1]["value"]) if c_far_run and centre and None not in
             (c_far_run["value"], centre[-1]["value"]) and c_far_run["status"] == "completed" else None)
    if c_space is not None:  # its levels refine the centre only: the last level's change and the far field count
        c_space = c_space + abs(c_backed[-1] - c_backed[-2]) + c_far if c_far is not None else None
    c_time = (scale * abs(c_bar_run["value"] - centre[-1]["value"]) if c_bar_run and centre and None not in
              (c_bar_run["value"], centre[-1]["value"]) and c_bar_run["status"] == "completed" else None)
    c_total = c_space + c_time if None not in (c_space, c_time) else None
    # a centre run that failed (diverged, checks failed, no event by its end) is a failure of the scene
    c_failed = [{"name": r["name"], "status": r["status"], "error": r.get("error") or "no centre event"}
                for r in [*centre, *checks] if r["status"] != "completed"
                or r["value"] is None]
    c_status = "failed" if c_failed else ("completed" if c_total is not None else "no_limit")
    summary = dict(relax[-1]["summary"] or {})
    steady = relax[-1]["steady"] or {}
    total = space + time_bar if None not in (space, time_bar) else None
    summary.update(
        merge_time=limit, merge_time_error=total, merge_time_error_space=space, merge_time_error_time=time_bar,
        merge_time_order=order, merge_time_rule=f"relaxation: the first T at which ||A(T) - A_inf||_1 < "
        f"{RELAX_LEVEL:g} ||A_inf||_1, A_inf the merged steady state on the same mesh; Richardson over "
        f"{', '.join(str(r['cells']) for r in relax)} cells",
        merge_time_runs=[{k: r[k] for k in ("name", "cells", "rtol", "value", "status", "wall_s", "unknowns")}
                         for r in [*relax, bar_run]],
        ridge_merge_time=c_limit, ridge_merge_time_error=c_total, ridge_merge_time_error_space=c_space,
        ridge_merge_time_error_time=c_time, ridge_merge_time_error_far_field=c_far, ridge_merge_time_order=c_order,
        ridge_merge_time_rule=f"the middle ridge: the first T at which A at the centre < {CENTRE_LEVEL:g} max A on "
        f"the line through both halo centres, on meshes graded toward the centre (levels "
        f"{', '.join(str(r['level']) for r in centre)}); Richardson over the levels, the space bar the "
        f"extrapolation's step plus the last level's change plus the far field's (the finest level's run on "
        f"levels graded from twice the cells)",
        ridge_merge_time_runs=[*centre, *checks],
        ridge_merge_status=c_status, ridge_merge_failed_runs=c_failed,
        ridge_count_merge_times={r["name"]: r["ridge_count"] for r in [*relax, *centre]},
        merge_status="completed" if limit is not None and total is not None else "unresolved",
        steady_state={k: steady.get(k) for k in ("status", "solver", "residual", "newton_iterations", "peak_r",
                                                 "peak_A", "centre_A", "min_A", "message", "solve_wall_s",
                                                 "failed_checks")})
    # an answer when the merge time is backed, the merged state found and no centre run failed (exit
    # status 0; a centre family whose runs all completed without a limit is said so in words)
    answer = summary["merge_status"] == "completed" and steady.get("status") == "steady" and not c_failed
    summary["status"], summary["steady"] = ("completed" if answer else "unresolved"), bool(steady.get("steady"))
    return summary


def merge_in_words(summary) -> str:
    """The scene's answer in one line."""
    t, bar = summary.get("merge_time"), summary.get("merge_time_error")
    if t is None or bar is None:
        runs = ", ".join(f"{r['cells']}: {r['value']} ({r['status']})" for r in summary.get("merge_time_runs", []))
        return f"the merge time is not backed (no converged limit over the resolutions: {runs})"
    words = (f"the halos merged (A within {100 * RELAX_LEVEL:g} % of the merged halo) at T = {t:.4f} +- {bar:.2g} "
             f"(space {summary['merge_time_error_space']:.1g}, time {summary['merge_time_error_time']:.1g}; "
             f"order {summary['merge_time_order']:.2g} in h)")
    c, cbar = summary.get("ridge_merge_time"), summary.get("ridge_merge_time_error")
    failed = summary.get("ridge_merge_failed_runs")
    if failed:
        words += "; the middle ridge's time FAILED (" + ", ".join(
            f"{r['name']}: {r['status']}, {r['error']}" for r in failed) + ")"
    elif c is not None and cbar is not None:
        words += f"; their middle ridge vanished at T = {c:.3f} +- {cbar:.2g}"
    else:
        values = ", ".join(f"{r['value']:.4g}" for r in summary.get("ridge_merge_time_runs", [])
                           if not r["name"].endswith(("_time_bar", "_far_field")))
        words += f"; their middle ridge's time has no limit over the levels ({values})"
    final = summary.get("steady_state") or {}
    if final.get("status") == "steady":
        words += (f"; the merged halo is steady (peak A = {final['peak_A']:.3g} at r = {final['peak_r']:.3f}, Newton "
                  f"residual {final['residual']:.1g})")
    if summary.get("geometry"):
        words += f" [computed on the {summary['geometry']}]"
    return words
