"""The 'newton' strategy of the run driver: a steady state of the coupled
equations F(V, A, e) = 0 (:mod:`dolfinx_halo.forms.steady`) by Newton's
method, and its linear stability.

Convergence is measured by the relative residual |F(w)| / |F(w_0)|, w_0 the
uniform initial state at the same parameters (A = 1, e = e_b, V from the force
balance): a fixed scale for each case, whatever the initial guess was. The
default target is 1e-10.

Globalisation. From the current state (a converged neighbour in a sweep, a
checkpoint) plain Newton with a backtracking line search is tried first; if
it fails, or when asked to start from the uniform state, pseudo-transient
continuation (PTC, :meth:`NewtonSolver.ptc`) runs from the uniform state with
a first step ``dt0`` that grows as the residual falls. PTC takes one Newton
step per time step and can miss a steady state that a patient time loop
reaches (a sharp ridge, e.g. myosin M = 5 at the halo parameters): last of
all, up to ``pseudo_time_steps`` steps of the certified pseudo-time loop run
from the uniform state and Newton starts from where they end. A state found
that way is still certified by Newton's residual, never by the rates.
"""

import time

import numpy as np

from .driver import Result, RunState, notify
from .solvers import SolverError
from .solvers.stability import growth_rates, stability_report

#: first PTC step, in units of 1 / max(1, Gamma)
PTC_DT0 = 0.2


def reference_norm(model, system):
    """|F| at the uniform initial state of the current parameters; the
    model's state is left as it was."""
    saved = [u.x.array.copy() for u in (model.A, model.e, model.V)]
    model.set_initial_state()
    system.load()
    norm = system.solver.residual_norm()
    for u, values in zip((model.A, model.e, model.V), saved):
        u.x.array[:] = values
    model.commit()
    return norm


def newton(model, tol=1e-10, initial="uniform", fallback=True, observers=(), t0=0.0, step0=0, dt0=None,
           max_ptc=300, stability=True, wall_max=None, pseudo_time_steps=20_000, cfl=16.0, **_):
    """Steady state by Newton (see the module docstring). ``initial`` is
    'uniform' (PTC from the uniform state) or 'current' (Newton from the
    model's state first, then PTC from the uniform state if ``fallback``).
    Status 'steady' when |F|/|F(w_0)| <= tol; then the model holds the state
    and ``result.stability`` its growth rates."""
    system = model.steady_system()  # set-up (forms, first use only), like the time loop's in Model()
    solver = system.solver
    start = time.perf_counter()
    result = Result("newton", t_end=t0, steps=step0)
    notify(observers, model, RunState(t0, step0, 0.0), start=True)
    ref = reference_norm(model, system)
    atol = tol * ref
    converged, norm, how = False, np.inf, ""
    try:
        if initial == "current":
            system.load()
            converged, its, norm = solver.solve(atol)
            result.iterations += its
            how = f"Newton from the given state, {its} iterations"
        if not converged and (fallback or initial != "current"):
            model.set_initial_state()
            system.load()
            gamma = float(model.c.Gamma.value)
            ptc_dt0 = dt0 or PTC_DT0 / max(1.0, gamma)

            def heard(step, dt, r):
                notify(observers, model, RunState(t0, step0 + result.iterations + step, dt, residual=r / ref))

            converged, steps, norm = solver.ptc(atol, ptc_dt0, max_steps=max_ptc, observer=heard,
                                                wall_max=wall_max)
            result.iterations += steps
            how = (how + "; failed, then " if how else "") + f"PTC from the uniform state, {steps} steps"
            if not converged and np.isfinite(norm):  # Newton from PTC's best iterate
                converged, its, norm = solver.solve(atol)
                result.iterations += its
                how += f", then Newton from its best iterate, {its} iterations"
            if not converged and pseudo_time_steps:
                converged, norm, more = _after_pseudo_time(model, system, atol, pseudo_time_steps, cfl)
                result.iterations += more[0]
                result.t_end = more[2]
                how += (f" (relative residual {norm / ref:.2g}); failed, then {more[1]} pseudo-time steps "
                        f"and Newton, {more[0]} iterations")
    except SolverError as err:
        result.status, result.message = "diverged", str(err)
    result.residual_abs, result.residual = float(norm), float(norm / ref) if ref > 0 else float(norm)
    result.steps = step0 + result.iterations
    result.wall_s = time.perf_counter() - start  # the solve; the eigenvalues have their own wall_s
    if converged:
        system.store()
        result.status = "steady"
        result.message = how
        if stability:
            t = time.perf_counter()
            result.stability = linear_stability(model)
            result.stability["wall_s"] = time.perf_counter() - t
    elif result.status != "diverged":
        finite = bool(np.isfinite(norm))
        result.status = "not_steady" if finite else "diverged"
        result.message = (f"{how}: relative residual {result.residual:.3g} above tol {tol:g}" if finite
                          else f"{how}: non-finite residual")
        if finite:
            system.store()  # the last iterate, for inspection; the status says what it is
    notify(observers, model, RunState(t0, result.steps, 0.0, residual=result.residual, final=True))
    return result


def _after_pseudo_time(model, system, atol, steps, cfl):
    """Pseudo-time steps from the uniform state, then Newton from where they end."""
    from .timestepping import pseudo_time, step_size

    model.set_initial_state()
    pt = pseudo_time(model, step_size(model, cfl), max_steps=steps, retries=1)
    if pt.status == "diverged":
        return False, np.inf, (0, pt.steps, pt.t_end)
    system.load()
    converged, its, norm = system.solver.solve(atol)
    return converged, norm, (its, pt.steps, pt.t_end)


def linear_stability(model, nev=8):
    """Growth rates of small perturbations of the model's steady state (the
    'stability' entry of summary.json; see dolfinx_halo.solvers.stability)."""
    system = model.steady_system()
    system.load()
    J = system.solver.jacobian()
    try:
        sigma, method = growth_rates(J, system.mass_matrix(), nev=nev)
    except Exception as err:  # SLEPc failures are reported, not fatal: the state stands
        return {"computed": False, "reason": f"eigenvalue solve failed: {err}"}
    return stability_report(sigma, method)
