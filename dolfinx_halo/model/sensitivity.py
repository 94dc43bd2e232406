"""Sensitivities of a steady state to the parameters.

At a steady state F(w; p) = 0 (the coupled system of :mod:`.steady`, its
Dirichlet rows w - g(p) included), differentiating in a parameter p gives

    J dw/dp = -dF/dp,      J = dF/dw at w,

one linear solve with the Newton Jacobian per parameter. dF/dp is the central
difference of the assembled residual at the fixed w (every parameter enters F
through a fem.Constant or the boundary velocity V0, so a difference costs two
assemblies and no compilation; F is polynomial in alpha, Gamma, M, B and V0's
boundary data, so the difference is exact to rounding there).
"""

from dataclasses import replace

import numpy as np
from dolfinx import fem

from ..compat import petsc_vec
from ..solvers import SolverError

#: relative step of the residual's central difference (of max(|p|, STEP_FLOOR))
STEP, STEP_FLOOR = 1e-5, 1e-3


def sensitivities(model, names) -> dict[str, dict[str, np.ndarray]]:
    """{name: {'V', 'A', 'e'} arrays of dofs (each part's collapsed space)} of
    d(state)/d(parameter) at the model's current (steady) state, for each
    parameter in ``names``; the model's state and parameters are left as they
    were. SolverError if a solve fails or a sensitivity is not finite."""
    system = model.steady_system()
    solver = system.solver
    params = model.params
    system.load()
    try:
        rhs = {name: _residual_difference(model, params, name) for name in names}
    finally:
        model.update_parameters(params)
    J = solver.jacobian()  # at the state (w is unchanged by the residuals above)
    solver.ksp.setOperators(J)
    dw = fem.Function(system.w.function_space)
    out = {}
    for name, b in rhs.items():
        solver.linear_solve(b, petsc_vec(dw))
        reason = solver.ksp.getConvergedReason()
        if reason <= 0:
            raise SolverError(f"the sensitivity solve for {name} did not converge (reason {reason})")
        dw.x.scatter_forward()
        out[name] = {key: dw.x.array[dofs].copy() for key, (_, _, dofs) in zip(("V", "A", "e"), system._parts)}
        if not all(np.all(np.isfinite(a)) for a in out[name].values()):
            raise SolverError(f"the sensitivity to {name} is not finite")
    return out


def _residual_difference(model, params, name):
    """-dF/dp at the system's w: the central difference of the assembled residual
    (one-sided where p - h would leave the parameter's range)."""
    solver = model.steady_system().solver
    value = getattr(params, name)
    h = STEP * max(abs(value), STEP_FLOOR)
    ends = []
    for v in (value + h, value - h if value - h > 0 or name == "M" else value):
        model.update_parameters(replace(params, **{name: v}))
        solver.residual_norm()
        ends.append((v, solver.b.copy()))
    (v1, b), (v0, b0) = ends
    b.axpy(-1.0, b0)
    b.scale(-1.0 / (v1 - v0))
    return b
