"""Resolution that follows the solution: when a steady state fails a check
that more cells would fix (positivity, a balance, the boundary layer, grid
oscillation), it is solved again on a mesh with twice the cells, starting
from the coarse state, until the checks pass or the cap is reached.

Policy (``Case.refine``): 'auto' doubles, 'off' reports the state as
'unresolved' with the fix. The default is 'auto' for steady runs of radial
geometries, where a doubling costs milliseconds, and 'off' on meshes (a
doubling is 4x the unknowns in 2D, 8x in 3D: asked for with --refine auto)
and for time-accurate runs (more cells also change the time step: the
guard's message says what to do). Caps: MAX_RADIAL_CELLS cells, and on
meshes MAX_MESH_DOUBLINGS doublings.
"""

import numpy as np

#: failed checks that a finer mesh can fix
RESOLUTION_CHECKS = {"positivity", "layer", "oscillation", "balance_A", "balance_e"}
REFINE_POLICIES = ("auto", "off")
MAX_RADIAL_CELLS = 6400
MAX_MESH_DOUBLINGS = 1


def policy(refine, geometry, steady):
    """The refinement policy in force: ``refine`` if given, else the default above."""
    if refine is not None:
        return refine
    return "auto" if (steady and geometry.radial) else "off"


def wants_refinement(result):
    """True when ``result`` is a found but unresolved answer whose failed
    checks are all resolution checks."""
    failed = set(result.failed_checks)
    return result.status == "unresolved" and result.found and bool(failed) and failed <= RESOLUTION_CHECKS


def next_cells(geometry, cells, base):
    """Twice ``cells``, or None past the cap (``base`` the cells asked for)."""
    if geometry.radial:
        return 2 * cells if 2 * cells <= MAX_RADIAL_CELLS else None
    return 2 * cells if 2 * cells <= base * 2 ** MAX_MESH_DOUBLINGS else None


def refine(model, result, solve, finer=None):
    """Double the cells while ``result`` (of ``model``) fails only resolution
    checks: each finer Model (kept in ``finer``, cells -> Model, for reuse)
    starts from the coarser state (:func:`transfer_state`) and is solved by
    ``solve(fine, transferred) -> Result``. When a finer level finds nothing,
    the coarser state stands (unresolved). Returns (result, the Model that
    holds it, the coarser levels as [{cells, failed_checks}])."""
    from .model import Model

    finer = {} if finer is None else finer
    solved, levels = model, []
    while wants_refinement(result):
        cells = next_cells(model.geometry, solved.cells, model.cells)
        if cells is None:
            result.message += f"; refinement stopped at the cap ({solved.cells} cells)"
            break
        if cells not in finer:
            finer[cells] = Model(model.geometry, model.params, cells, model.degree, model.vdegree, model.comm)
        fine = finer[cells]
        fine.update_parameters(model.params)
        moved = transfer_state(solved, fine)
        fine.solve_velocity()
        attempt = solve(fine, moved)
        if not attempt.found:
            result.message += f"; at {cells} cells no steady state was found ({attempt.status})"
            break
        levels.append({"cells": solved.cells, "failed_checks": result.failed_checks})
        attempt.message = f"refined from {solved.cells} cells: {attempt.message}"
        result, solved = attempt, fine
    return result, solved, levels


def transfer_state(source, target):
    """Start ``target`` (a finer Model of the same radial geometry) from the
    state of ``source``, by linear interpolation in R (collective); on meshes
    the target keeps its uniform initial state. Returns True if transferred."""
    if not (source.geometry.radial and target.geometry.radial):
        return False
    from .evaluation import radial_profile

    columns = radial_profile({"A": source.A, "e": source.e, "V": source.velocity_in_Q()})
    columns = source.comm.bcast(columns, root=0)
    for u, name in ((target.A, "A"), (target.e, "e"), (target.V, "V")):
        x = u.function_space.tabulate_dof_coordinates()[:, 0]
        u.x.array[:] = np.interp(x, columns["r"], columns[name])
        u.x.scatter_forward()
    target.commit()
    return True
