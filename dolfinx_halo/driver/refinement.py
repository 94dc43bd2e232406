"""Resolution that follows the solution.

* :func:`refine`: when a steady state fails only checks that more cells would
  fix (positivity, a balance, the boundary layer, grid oscillation), it is
  solved again on a finer mesh, starting from the coarse state moved across
  (Geometry.transfer), until the checks pass or the cap: a radial geometry's
  next mesh of twice the cells (Policy.finer_cells); a 2D or 3D mesh refined
  locally where A varies (Policy.grades: one :func:`graded` level at a time, up
  to Policy.max_levels; a uniform doubling is 4x the unknowns in 2D and a dense
  centre or a layer is a few of the cells).
* :func:`graded`: local refinement chosen by an indicator, level by level: the
  cells where A varies by more than a fraction of its size (an unresolved zero
  of A: near one A ~ r, and a cell of size h at distance r varies by ~h/r)
  are refined, the state moved to the new mesh and solved there again, so the
  mesh grades toward the zero (h ~ r) one level deeper each time.

The policy ('auto' or 'off') is the case's, else the geometry's default
(Policy.default_refinement: 'auto' for steady radial runs, where a doubling
costs milliseconds, and for steady runs on 2D meshes, graded; 'off' on 3D
meshes and for time-accurate runs, whose time step more cells would change).
"""

from typing import Any

import numpy as np
from mpi4py import MPI

from ..compat import cell_dofs, refine_cells
from ..model import Model
from .checks import oscillating
from .policy import policy_for
from .result import Result
from .strategies import Newton

#: a mesh grades where A varies by more than this fraction of its size within a cell (an
#: unresolved zero, peak or layer; demo_merge's centre family takes the same)
GRADE_THETA = 0.25
#: the PTC steps a graded level takes from the state moved to it when Newton from it fails (the
#: square's dense centre, stress case 137 of the paper box: 21 and 9 from 32 cells)
GRADED_PTC_STEPS = 50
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
        fine = _finer(model, solved, finer, set(result.failed_checks))
        if fine is None:
            result.add_message(f"refinement stopped at the cap ({mesh_in_words(solved)})")
            break
        moved = model.geometry.transfer(solved, fine)
        fine.solve_velocity()
        # a graded level goes on from the state moved to it only (the search from the uniform
        # state on a 2D mesh costs minutes): Newton, then at most GRADED_PTC_STEPS of PTC from it
        graded = fine.levels > 0 and moved
        fallback = not graded and (ptc_max_cells is None or fine.cells <= ptc_max_cells)
        extra: dict[str, Any] = {"pseudo_time_steps": 0} if moved else {}
        if graded:
            extra["max_ptc"] = GRADED_PTC_STEPS
        newton = Newton(tol=tol, initial="current" if moved else "uniform", fallback=fallback,
                        stability=stability, ptc_from_current=moved, **extra)
        attempt = newton.run(fine)
        if not attempt.found:
            result.add_message(f"at {mesh_in_words(fine)} no steady state was found ({attempt.status})")
            break
        levels.append({"cells": solved.cells, "levels": solved.levels, "failed_checks": result.failed_checks})
        attempt.message = f"refined from {mesh_in_words(solved)}: {attempt.message}"
        result, solved = attempt, fine
    return result, solved, levels


def _finer(model, solved, finer, failed=frozenset()) -> Model | None:
    """The Model one refinement finer than ``solved`` (``model`` the run's own), or None at
    the policy's cap: on a mesh that grades, ``solved``'s mesh refined where A varies by
    more than GRADE_THETA of itself in a cell (:func:`marked`), around the grid-scale
    extrema the 'oscillation' check counts and, where a balance fails (``failed``: the
    failed checks), along the assembling boundary (docs/numerics.md); else the geometry's mesh of
    Policy.finer_cells (kept in ``finer``: a study's next case reuses it). A graded level past
    Policy.max_growth times the run's own nodes is past the cap too."""
    chosen = policy_for(model.geometry)
    if chosen.grades:
        if solved.levels >= chosen.max_levels:
            return None
        cells = np.union1d(marked(solved, GRADE_THETA), _cells_of(solved, oscillating(solved)))
        if failed & {"balance_A", "balance_e"}:  # with Dirichlet data the discrete balances are off
            cells = np.union1d(cells, solved.boundary_cells())  # by what the boundary cells hold
        if solved.comm.allreduce(cells.size, op=MPI.SUM) == 0:
            return None
        fine = _refined_model(solved, cells)
        # most cells marked: a doubling or more a level
        return fine if _nodes(fine.mesh) <= chosen.max_growth * _nodes(model.mesh) else None
    n = chosen.finer_cells(solved.cells, model.cells)
    if n is None:
        return None
    if n not in finer:
        finer[n] = Model(model.geometry, model.params, n, model.degree, model.vdegree, model.comm)
    finer[n].update_parameters(model.params)
    return finer[n]


def _nodes(mesh) -> int:
    return int(mesh.geometry.index_map().size_global)


def mesh_in_words(model) -> str:
    """'64 cells', or '32 cells graded 2 levels (6181 nodes)' for a locally refined mesh."""
    if not model.levels:
        return f"{model.cells} cells"
    nodes = _nodes(model.mesh)
    return f"{model.cells} cells graded {model.levels} level{'s' if model.levels > 1 else ''} ({nodes} nodes)"


def _cells_of(model, dofs) -> np.ndarray:
    """The owned cells that hold one of the flagged (boolean mask) dofs of A's space."""
    n = model.mesh.topology.index_map(model.mesh.topology.dim).size_local
    return np.flatnonzero(dofs[cell_dofs(model.Q)[:n]].any(axis=1))


def _refined_model(coarse, cells) -> Model:
    """A Model of ``coarse``'s discretisation on its mesh with ``cells`` (owned) refined."""
    return Model(coarse.geometry, coarse.params, coarse.cells, coarse.degree, coarse.vdegree, coarse.comm,
                 mesh=refine_cells(coarse.mesh, cells), levels=coarse.levels + 1)


def marked(model, theta) -> np.ndarray:
    """The owned cells where A varies by more than ``theta`` of its size (:func:`relative_variation`)."""
    return np.flatnonzero(relative_variation(model) > theta)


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
        cells = marked(coarse, theta)
        if coarse.comm.allreduce(cells.size, op=MPI.SUM) == 0:
            break
        fine = _refined_model(coarse, cells)
        coarse.geometry.transfer(coarse, fine)
        fine.solve_velocity()
        solve(fine)
        out.append(fine)
    return out
