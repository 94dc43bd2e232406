"""The public functions beyond one run, for scripts and notebooks: a run folder
read back (:func:`open_run`), the studies as functions of Cases (sweep,
phase, boundaries, merge, stress, bench) and the fit of measured profiles (fit). Each returns plain results (a list of
PointResult, or the summary dict its summary.json holds) and leaves files only
where it is given ``out``; a study that needs a folder for its work uses a
temporary one, removed afterwards.
"""

import contextlib
import json
import os
import shutil
import tempfile
from dataclasses import replace
from typing import TYPE_CHECKING, Any

from mpi4py import MPI

from .case import read_case
from .driver import Result
from .io.files import read_csv, write_csv
from .studies.sweep import PointResult, grid
from .studies.sweep import sweep as _sweep

if TYPE_CHECKING:
    from .studies.fit import FitResult

#: summary.json keys renamed since (old: new), read under their new name by open_run
RENAMED_KEYS = {"center_A": "centre_A"}
#: the PointResult columns a sweep's sweep.csv holds (besides the parameters)
SWEEP_COLUMNS = ("status", "location", "peak_r", "peak_A", "centre_A", "min_A", "residual", "cells", "wall_s")


def open_run(folder) -> Result:
    """The Result of the run written in ``folder``: status and run facts from
    summary.json (``summary`` is that file's dict), ``profile`` the columns of
    profile.csv (radial runs; None where there is none), ``case`` from
    case.json (keys renamed since are read under today's name: RENAMED_KEYS).
    No model: the fields are in the folder's XDMF files."""
    with open(os.path.join(folder, "summary.json")) as f:
        summary = json.load(f)
    for old, key in RENAMED_KEYS.items():  # a folder written before a key was renamed reads as today's
        if old in summary and key not in summary:
            summary[key] = summary.pop(old)
    path = os.path.join(folder, "profile.csv")
    profile = read_csv(path) if os.path.exists(path) else None
    case_path = os.path.join(folder, "case.json")
    case = read_case(case_path) if os.path.exists(case_path) else None
    return Result.from_facts(summary, profile=profile, case=case)


def sweep(case, points=None, out=None, comm=MPI.COMM_WORLD, log=None, **axes) -> list[PointResult]:
    """Steady states of ``case``'s discretisation at each Parameters of
    ``points``, or at every combination of ``axes`` (name -> values, the first
    slowest; the other parameters ``case``'s), each continued from its
    neighbours (dolfinx_halo.studies.sweep). Returns the PointResults in order
    (each with its radial ``profile``); with ``out``, also out/sweep.csv."""
    points = list(points) if points is not None else grid(case.params, **axes)
    if not points:
        raise ValueError("sweep: give points or at least one axis of values")
    results = _sweep(replace(case, steady=True, T=None), points, comm=comm, log=log)
    if out is not None:
        if comm.rank == 0:
            os.makedirs(out, exist_ok=True)
        names = [n for n in results[0].params if isinstance(results[0].params[n], float)]
        columns = {n: [r.params[n] for r in results] for n in names}
        columns.update({k: [getattr(r, k) for r in results] for k in SWEEP_COLUMNS})
        write_csv(os.path.join(out, "sweep.csv"), columns, comm)
    return results


@contextlib.contextmanager
def _folder(out, comm):
    """``out``, or a temporary folder (the same on every rank) removed afterwards."""
    if out is not None:
        yield out
        return
    path = comm.bcast(tempfile.mkdtemp(prefix="dolfinx_halo_") if comm.rank == 0 else None, root=0)
    try:
        yield path
    finally:
        comm.barrier()
        if comm.rank == 0:
            shutil.rmtree(path, ignore_errors=True)


def phase(case, alphas, gammas, v0s, out=None, comm=MPI.COMM_WORLD, log=print, **options) -> dict[str, Any]:
    """The phase diagram of ``case`` over alphas x gammas x v0s
    (dolfinx_halo.studies.phase.run_phase); returns its summary."""
    from .studies.phase import run_phase

    with _folder(out, comm) as folder:
        return run_phase(case, folder, alphas, gammas, v0s, comm=comm, log=log, **options)


def boundaries(case, box=None, grid_points=None, finer=None, out=None, comm=MPI.COMM_WORLD,
               log=print) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """The phase boundaries of ``case``'s alpha in the (Gamma, V0) ``box``, traced
    as curves on its graded mesh (dolfinx_halo.studies.boundaries); returns
    (summary, rows)."""
    from .studies import boundaries as b

    geometry = case.geometry_object().meshed("graded")
    with _folder(out, comm) as folder:
        return b.run_boundaries(geometry, case.cells, case.params, folder, box=box or b.BOX,
                                n=grid_points or b.GRID, finer=finer, comm=comm, log=log)


def merge(case=None, quick=False, out=None, comm=MPI.COMM_WORLD, log=print) -> dict[str, Any]:
    """The merge of two halos (demo_merge's families and extrapolated merge time)
    from ``case`` (default: the scene's own, quick or not); returns the summary."""
    from .scenes import load, scene_case
    from .studies.merge import merge_scene

    case = case or scene_case(load("demo_merge"), quick)
    with _folder(out, comm) as folder:
        return merge_scene(case, folder, comm=comm, log=log)


def stress(points=500, seed=0, quick=False, box="cli", out=None, comm=MPI.COMM_WORLD, log=print) -> dict[str, Any]:
    """The stress suite (dolfinx_halo.studies.stress): random cases over ``box``
    judged from their files; returns the summary (counts, silent failures)."""
    from .studies.stress import run_stress

    with _folder(out, comm) as folder:
        return run_stress(folder, points, seed, quick, comm=comm, log=log, box=box)


def fit(profiles=(), geometry="sphere", names=("Gamma", "V0", "alpha"), fixed=None, start=None, radii=None,
        cells=None, starts=None, bootstrap=0, out=None, comm=MPI.COMM_WORLD, log=None, images=(),
        background=None, noise="additive", velocity=None, frap=None, frap_region=(0.0, 0.3)) -> "FitResult":
    """The parameters ``names`` fitted to ``profiles`` (CSV paths, read with
    ``radii`` in micrometres if given, or Profiles) or to ``images`` (image paths, their
    profiles made with the ``background`` if given, else measured, and ``radii`` overriding
    their pixel sizes; or ImageProfiles) over the steady states of a
    radial ``geometry`` (dolfinx_halo.studies.fit), the other parameters
    ``fixed`` ({name: value}, else the model's defaults), the search centred on
    ``start`` ({name: value}); ``noise`` the noise model ('additive', 'proportional',
    'poisson': the weights from the model's means, iteratively); ``velocity`` a measured velocity
    profile of the first droplet (a CSV path with r, v[, weight], r as its density's, v in the
    model's units, or a Profile), fitted jointly; ``frap`` a FRAP recovery of the first droplet
    (a CSV path with t, F[, weight] of the bleached ``frap_region`` (R1, R2), or a Recovery),
    fitted jointly; with ``bootstrap`` that many
    parametric refits. Returns the FitResult (estimates, standard_errors, intervals,
    intervals_95, words, ...); with ``out``, also fit.json (its dict: ``result.summary``),
    fit.png, fitted.csv, case.json there, and for images the profiles they gave (profile.csv)."""
    from .parameters import Parameters
    from .studies import fit as fitting
    from .studies.fit import report

    if images and profiles:
        raise ValueError("give profiles or images, not both")
    if images:  # paths made into ImageProfiles (their radii from ``radii`` or their pixel sizes)
        made = list(images) if all(isinstance(i, fitting.ImageProfile) for i in images) else \
            fitting.profile_images(images, radii, background)
        data = [i.profile for i in made]
    else:
        made, radii = [], list(radii) if radii is not None else [None] * len(profiles)
        data = [p if isinstance(p, fitting.Profile) else fitting.read_profile(p, r) for p, r in zip(profiles, radii)]
    options = {k: v for k, v in (("cells", cells), ("starts", starts)) if v is not None}
    base = replace(Parameters(), **(fixed or {}), **(start or {}))
    if velocity is not None and not isinstance(velocity, fitting.Profile):
        velocity = fitting.read_velocity(velocity, data[0].radius_um)
    flows = [velocity] + [None] * (len(data) - 1) if velocity is not None else None
    if frap is not None and not isinstance(frap, fitting.Recovery):
        frap = fitting.read_recovery(frap, frap_region)
    recoveries = [frap] + [None] * (len(data) - 1) if frap is not None else None
    result = fitting.fit(data, geometry, list(names), base, log=log, comm=comm, noise=noise, velocities=flows,
                         recoveries=recoveries, **options)
    if bootstrap:
        result.bootstrap = fitting.bootstrap(result, bootstrap, comm=comm)
    if out is not None:
        result.summary = report.write(result, out, comm, result.bootstrap, images=made)
    return result


def fit_coverage(truth, replicates=100, noise="poisson", names=("Gamma", "V0", "alpha"), seed=0,
                 comm=MPI.COMM_WORLD) -> dict[str, Any]:
    """How often the fit's 95 % intervals cover ``truth`` (Parameters) over ``replicates``
    synthetic confocal images with ``noise`` (dolfinx_halo.studies.fit.coverage); the replicates
    dealt to the ranks. Returns {'covered' {name: fraction}, 'fitted', 'failed', 'rows', ...}."""
    from .studies.fit.coverage import coverage

    return coverage(truth, replicates, noise, names=names, seed=seed, comm=comm)


def bench(quick=False, out=None, comm=MPI.COMM_WORLD, log=print) -> dict[str, Any]:
    """Run time against error of every method (dolfinx_halo.studies.bench); returns the summary."""
    from .studies.bench import run_bench

    with _folder(out, comm) as folder:
        return run_bench(folder, quick, comm=comm, log=log)

