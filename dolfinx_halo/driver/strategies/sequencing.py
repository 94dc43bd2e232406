"""Newton from the states of other meshes (the 'newton' strategy's globalisation methods
'deepen', 'via-uniform' and 'coarse'; :mod:`.newton`): each solves the other mesh by a
Newton of the caller's kind, moves its state across (Geometry.transfer) and certifies the
result by Newton on the model's own mesh. Each returns (converged, |F|, what it did)."""

import numpy as np

#: 'via-uniform': the uniform mesh's cells, as a fraction of the graded mesh's (sphere halo, 256
#: cells: 1 -> 0.096 s, 8 -> 0.065 s, against 0.142 s deepening and 0.038 s on the uniform mesh)
VIA_UNIFORM_COARSENING = 8
#: the inner ends a graded mesh is deepened through ('deepen'), outside in
DEEPEN = (1e-2, 1e-3, 1e-4, 1e-5, 1e-6)
#: 'coarse': each coarser mesh has 1 / COARSENING of the cells, down to no fewer than COARSE_CELLS
COARSENING, COARSE_CELLS = 2, 32


def deepen(newton, model, tols, result) -> tuple[bool, float, str]:
    """A mesh that leaves out a singular centre, reached from outside in: PTC on the
    mesh ending at DEEPEN[0], then Newton on each mesh reaching a decade deeper from
    the coarser state's power laws (Geometry.transfer), last on the model's own."""
    geometry, target = model.geometry, model.geometry.inner_end
    ends = [r for r in DEEPEN if r > target * (1 + 1e-9)]
    if not ends:
        return False, np.inf, "no shallower mesh to start from"
    previous, words = None, []
    for r_min in [*ends, target]:
        last = r_min == target
        step = model if last else model.companion(geometry.with_inner_end(r_min))
        if previous is None:
            found = type(newton)(tol=newton.tol, globalisation=("ptc",), stability=False,
                                 centre_regime=False).solve(step)
        else:
            geometry.transfer(previous, step)
            found = type(newton)(tol=newton.tol, initial="current", fallback=False, stability=False,
                           centre_regime=False).solve(step)
        result.iterations += found.iterations
        words.append(f"{r_min:g}: {found.iterations}")
        if found.status != "steady":
            return False, found.residual_abs or np.inf, f"deepening the inner end ({', '.join(words)}) failed"
        previous = step
    system = model.steady_system()
    return True, system.solver.residual_norm(), f"deepening the inner end to {target:g} ({', '.join(words)} " \
                                                  f"iterations)"

def via_uniform(newton, model, tols, result) -> tuple[bool | np.bool_, float, str]:
    """A graded mesh's state from the uniform mesh's at 1 / VIA_UNIFORM_COARSENING of
    its cells (PTC there costs little), moved across (Geometry.transfer) and solved
    by Newton: a regular centre needs no deepening."""
    uniform = model.companion(model.geometry.meshed("uniform"), max(1, model.cells // VIA_UNIFORM_COARSENING))
    found = type(newton)(tol=newton.tol, stability=False, centre_regime=False, pseudo_time_steps=0).solve(uniform)
    result.iterations += found.iterations
    if found.status != "steady":
        return False, np.inf, f"the uniform mesh's state ({found.status})"
    converged, its, norm = moved_and_solved(uniform, model, tols, result)
    return converged, norm, f"from the uniform mesh's state ({found.iterations} iterations), {its} iterations"


def coarse_applies(model) -> bool:
    """Whether 'coarse' has a coarser mesh to start from: COARSE_CELLS or more there, and
    states that move between meshes (Geometry.moves_states)."""
    return model.cells // COARSENING >= COARSE_CELLS and model.geometry.moves_states(model)


def coarse(newton, model, tols, result) -> tuple[bool | np.bool_, float, str]:
    """The state of the mesh of 1 / COARSENING of the cells (found by this strategy
    from the uniform state there: recursively coarser first), moved across
    (Geometry.transfer) and solved by Newton."""
    coarse = model.companion(model.geometry, model.cells // COARSENING)
    found = type(newton)(tol=newton.tol, stability=False, cfl=newton.cfl, pseudo_time_steps=newton.pseudo_time_steps,
                         globalisation=newton.globalisation).solve(coarse)
    result.iterations += found.iterations
    result.steps += found.steps - found.iterations
    if found.status != "steady":
        return False, np.inf, f"the state on {coarse.cells} cells ({found.status})"
    converged, its, norm = moved_and_solved(coarse, model, tols, result)
    return converged, norm, f"from the state on {coarse.cells} cells ({found.message}), {its} iterations"


def moved_and_solved(source, model, tols, result) -> tuple[bool | np.bool_, int, float]:
    """The state of ``source`` moved to ``model`` (Geometry.transfer, V solved), then
    Newton there: (converged, iterations, |F|)."""
    model.geometry.transfer(source, model)
    model.solve_velocity()
    system = model.steady_system()
    system.load()
    converged, its, norm = system.solver.solve(*tols)
    result.iterations += its
    return converged, its, norm
