"""Resolution that follows the solution.

* :func:`refine`: when a steady state fails only checks that more cells would
  fix (positivity, a balance, the boundary layer, grid oscillation), it is
  solved again on the geometry's next finer mesh (Policy.finer_cells: twice
  the cells, up to a cap), starting from the coarse state moved across
  (Geometry.transfer), until the checks pass or the cap.
* :func:`graded`: local refinement chosen by an indicator, level by level: the
  cells where A varies by more than a fraction of its size (an unresolved zero
  of A: near one A ~ r, and a cell of size h at distance r varies by ~h/r)
  are refined, the state moved to the new mesh and solved there again, so the
  mesh grades toward the zero (h ~ r) one level deeper each time.

The policy ('auto' or 'off') is the case's, else the geometry's default
(Policy.default_refinement: 'auto' for steady radial runs, where a doubling
costs milliseconds; 'off' on meshes and for time-accurate runs, whose time
step more cells would change).
"""

from typing import Any

import numpy as np
from mpi4py import MPI

from ..compat import cell_dofs, refine_cells
from ..model import Model
from .policy import policy_for
from .result import Result
from .strategies import Newton

#: failed checks that a finer mesh can fix
RESOLUTION_CHECKS = {"positivity", "layer", "oscillation", "balance_A", "balance_e"}
REFINE_POLICIES = ("auto", "off")


def policy(refine, geometry, steady) -> str:
    """The refinement policy in force: ``refine`` if given, else the geometry's default."""
    return refine if refine is not None else policy_for(geometry).default_refinement(steady)


def wants_refinement(result) -> bool:
    """True when ``result`` is a found but unresolved answer whose failed
    checks are all resolution checks."""
    failed = set(result.failed_checks)
    return result.status == "unresolved" and result.found and bool(failed) and failed <= RESOLUTION_CHECKS


#: a study's refined point falls back on PTC from the uniform state only up to this many cells
#: (PTC at 6400 cells cost ~3 s a point in demo_phase)
PTC_MAX_CELLS = 500


def refine(model, result, tol=1e-10, stability=False, finer=None,
           ptc_max_cells=None) -> tuple[Result, Model, list[dict[str, Any]]]:
    """Solve again on finer meshes while ``result`` (of ``model``) fails only
    resolution checks: Newton from the coarser state moved across (then PTC
    from the uniform state, on meshes of at most ``ptc_max_cells`` cells if
    given; PTC alone when the geometry moves no state). ``finer`` (cells ->
    Model) keeps the finer Models for reuse. When a finer level finds
    nothing, the coarser state stands (unresolved). Returns (result, the Model that holds it, the coarser levels
    as [{cells, failed_checks}])."""
    finer = {} if finer is None else finer
    solved, levels = model, []
    while wants_refinement(result):
        cells = policy_for(model.geometry).finer_cells(solved.cells, model.cells)
        if cells is None:
            result.add_message(f"refinement stopped at the cap ({solved.cells} cells)")
            break
        if cells not in finer:
            finer[cells] = Model(model.geometry, model.params, cells, model.degree, model.vdegree, model.comm)
        fine = finer[cells]
        fine.update_parameters(model.params)
        moved = model.geometry.transfer(solved, fine)
        fine.solve_velocity()
        fallback = ptc_max_cells is None or cells <= ptc_max_cells
        extra: dict[str, Any] = {"pseudo_time_steps": 0} if moved else {}
        newton = Newton(tol=tol, initial="current" if moved else "uniform", fallback=fallback,
                        stability=stability, ptc_from_current=moved, **extra)
        attempt = newton.run(fine)
        if not attempt.found:
            result.add_message(f"at {cells} cells no steady state was found ({attempt.status})")
            break
        levels.append({"cells": solved.cells, "failed_checks": result.failed_checks})
        attempt.message = f"refined from {solved.cells} cells: {attempt.message}"
        result, solved = attempt, fine
    return result, solved, levels


def relative_variation(model) -> np.ndarray:
    """Per owned cell: (max A - min A) / max |A| over its dofs."""
    n = model.mesh.topology.index_map(model.mesh.topology.dim).size_local
    a = model.A.x.array[cell_dofs(model.Q)[:n]]
    return (a.max(axis=1) - a.min(axis=1)) / np.maximum(np.abs(a).max(axis=1), 1e-300)


def graded(model, levels, theta, solve) -> list[Model]:
    """Models on meshes graded toward the unresolved zeros of A: level k + 1 is
    level k's mesh with the cells whose relative variation of A exceeds
    ``theta`` refined, the state moved across and ``solve(model)`` run on it.
    Returns the Models of levels 0 (``model``) to ``levels``."""
    out = [model]
    for _ in range(levels):
        coarse = out[-1]
        marked = np.flatnonzero(relative_variation(coarse) > theta)
        if coarse.comm.allreduce(marked.size, op=MPI.SUM) == 0:
            break
        mesh = refine_cells(coarse.mesh, marked)
        fine = Model(coarse.geometry, coarse.params, coarse.cells, coarse.degree, coarse.vdegree, coarse.comm,
                     mesh=mesh)
        coarse.geometry.transfer(coarse, fine)
        fine.solve_velocity()
        solve(fine)
        out.append(fine)
    return out
