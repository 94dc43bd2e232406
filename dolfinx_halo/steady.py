"""The 'newton' strategy of the run driver: a steady state of the coupled
equations F(V, A, e) = 0 (:mod:`dolfinx_halo.forms.steady`) by Newton's
method, and its linear stability.

Convergence is measured by the relative residual |F(w)| / |F(w_0)|, w_0 the
uniform initial state at the same parameters (A = 1, e = e_b, V from the force
balance): a fixed scale for each case, whatever the initial guess was. The
default target is 1e-10.

Globalisation. From the current state (a converged neighbour in a sweep, a
checkpoint) plain Newton with a backtracking line search is tried first; if
it fails, or when asked to start from the uniform state, the geometry's
globalisation methods are tried in turn (Geometry.newton_globalisation):

* 'ptc': pseudo-transient continuation (:meth:`NewtonSolver.ptc`) from the
  uniform state with a first step ``dt0`` that grows as the residual falls,
  then Newton from its best iterate (radial geometries: first);
* 'pseudo-time': the certified pseudo-time loop from the uniform state (to
  rates WARM_TOL when it comes first, as on meshes, where a factorisation of
  the coupled Jacobian costs many time steps; to 1e-6 as the last resort of
  the radial case, where PTC can miss a steady state that a patient time loop
  reaches: a sharp ridge, e.g. myosin M = 5 at the halo parameters), then
  Newton from where it ends.

A state is always certified by Newton's residual, never by the rates. Where
the residual stalls at its rounding floor above tol (fine radial meshes) but
below FLOOR_TOL, the state is certified by the Newton correction being at
rounding (NewtonSolver.solve); the residual check then takes the attained
floor as its limit and the message says so.
"""

import time

import numpy as np

from .driver import Result, RunState, notify
from .solvers import SolverError
from .solvers.stability import growth_rates, stability_report
from .timestepping import pseudo_time, step_size

#: first PTC step, in units of 1 / max(1, Gamma)
PTC_DT0 = 0.2
#: mean rates at which a pseudo-time warm start hands over to Newton (small square of
#: demo_merge: 1e-3 took 362 steps + 3 iterations, 8.9 s; 1e-2 212 + 5, 6.1 s; 3e-2 failed)
WARM_TOL = 1e-2
#: a relative residual below this that stalls is tested for the rounding floor
FLOOR_TOL = 1e-7


def reference_norm(model, system):
    """|F| at the uniform initial state of the current parameters (computed
    once per parameter set: continuation calls Newton many times at one); the
    model's state is left as it was."""
    key = tuple(model.params.as_dict().values())
    if system.reference.get("key") != key:
        saved = model.snapshot()
        model.set_initial_state()
        system.load()
        system.reference = {"key": key, "norm": system.solver.residual_norm()}
        model.restore(saved)
    return system.reference["norm"]


def newton(model, tol=1e-10, initial="uniform", fallback=True, observers=(), t0=0.0, step0=0, dt0=None,
           max_ptc=300, pseudo_time_steps=20_000, cfl=None, globalisation=None, **_):
    """Steady state by Newton (see the module docstring). ``initial`` is
    'uniform' or 'current' (Newton from the model's state first, then, if
    ``fallback``, from the uniform state). From the uniform state the
    ``globalisation`` methods are tried in turn ('ptc', 'pseudo-time'; default:
    the geometry's). Status 'steady' when |F|/|F(w_0)| <= tol; then the model
    holds the state. ``stability`` is the driver's (dolfinx_halo.driver.run): the
    growth rates of a steady state that passes its checks."""
    system = model.steady_system()  # set-up (forms, first use only), like the time loop's in Model()
    solver = system.solver
    start = time.perf_counter()
    result = Result("newton", t_end=t0, steps=0)  # counts time steps (pseudo-time) until the end
    notify(observers, model, RunState(t0, step0, 0.0), start=True)
    ref = reference_norm(model, system)
    tols = tol * ref, max(FLOOR_TOL, tol) * ref  # (|F| target, the floor below which a stall is tested)
    converged, norm, how = False, np.inf, []
    cfl = cfl or model.geometry.pseudo_time_cfl
    try:
        if initial == "current":
            system.load()
            converged, its, norm = solver.solve(*tols)
            result.iterations += its
            how.append(f"Newton from the given state, {its} iterations")
        if not converged and (fallback or initial != "current"):
            for method in globalisation or model.geometry.newton_globalisation:
                if method == "ptc":
                    converged, norm, words = _ptc(model, system, tols, ref, result, observers, t0, step0,
                                                  dt0, max_ptc)
                elif pseudo_time_steps:
                    first = method == (globalisation or model.geometry.newton_globalisation)[0]
                    converged, norm, words = _after_pseudo_time(model, system, tols, pseudo_time_steps, cfl,
                                                                WARM_TOL if first else 1e-6, result,
                                                                [_StepsOnly(o) for o in observers])
                else:
                    continue
                how.append(words + ("" if converged else f" (relative residual {norm / ref:.2g})"))
                if converged:
                    break
    except SolverError as err:
        result.status, result.message = "diverged", str(err)
    how = "; failed, then ".join(how)
    result.residual_abs, result.residual = float(norm), float(norm / ref) if ref > 0 else float(norm)
    result.steps = step0 + result.iterations + result.steps
    result.wall_s = time.perf_counter() - start  # the solve; the eigenvalues have their own wall_s
    if converged:
        system.store()
        result.status = "steady"
        result.message = how
        if solver.floor is not None and result.residual > tol:  # certified by the correction
            result.residual_limit = result.residual
            result.message += (f" (converged to rounding: residual floor {result.residual:.2g} above tol "
                               f"{tol:g}, Newton correction {solver.floor:.1g} of |w|)")
    elif result.status != "diverged":
        finite = bool(np.isfinite(norm))
        result.status = "not_steady" if finite else "diverged"
        result.message = (f"{how}: relative residual {result.residual:.3g} above tol {tol:g}" if finite
                          else f"{how}: non-finite residual")
        if finite:
            system.store()  # the last iterate, for inspection; the status says what it is
    notify(observers, model, RunState(t0, result.steps, 0.0, residual=result.residual, final=True))
    return result


def _ptc(model, system, tols, ref, result, observers, t0, step0, dt0, max_ptc):
    """PTC from the uniform state, then Newton from its best iterate."""
    model.set_initial_state()
    system.load()
    ptc_dt0 = dt0 or PTC_DT0 / max(1.0, float(model.c.Gamma.value))

    def heard(step, dt, r):
        notify(observers, model, RunState(t0, step0 + result.iterations + step, dt, residual=r / ref))

    converged, steps, norm = system.solver.ptc(tols[0], ptc_dt0, max_steps=max_ptc, observer=heard,
                                               floor_atol=tols[1])
    result.iterations += steps
    words = f"PTC from the uniform state, {steps} steps"
    if not converged and np.isfinite(norm):
        converged, its, norm = system.solver.solve(*tols)
        result.iterations += its
        words += f", then Newton from its best iterate, {its} iterations"
    return converged, norm, words


class _StepsOnly:
    """An observer that hears the steps of an inner time loop, not its start or end
    (the Newton run has its own)."""

    def __init__(self, observer):
        self.observer = observer

    def __call__(self, model, state):
        if not state.final:
            self.observer(model, state)


def _after_pseudo_time(model, system, tols, steps, cfl, tol, result, observers=()):
    """Pseudo-time steps from the uniform state until the mean rates are below
    ``tol`` (certified; or ``steps`` steps), then Newton from where they end.
    ``observers`` hear the time steps (monitors of the time loop's dynamics)."""
    model.set_initial_state()
    pt = pseudo_time(model, step_size(model, cfl), tol=tol, max_steps=steps, retries=1, observers=observers)
    result.t_end = pt.t_end
    result.steps += pt.steps
    words = f"{pt.steps} pseudo-time steps (rates to {tol:g}: {pt.status})"
    if pt.status == "diverged":
        return False, np.inf, words
    system.load()
    converged, its, norm = system.solver.solve(*tols)
    result.iterations += its
    return converged, norm, words + f", then Newton, {its} iterations"


def linear_stability(model, nev=12):
    """Growth rates of small perturbations of the model's steady state (the
    'stability' entry of summary.json; see dolfinx_halo.solvers.stability)."""
    system = model.steady_system()
    system.load()
    J = system.solver.jacobian()
    try:
        sigma, method = growth_rates(J, system.mass_matrix(), nev=nev, banded=model.geometry.radial)
    except Exception as err:  # SLEPc failures are reported, not fatal: the state stands
        return {"computed": False, "reason": f"eigenvalue solve failed: {err}"}
    return stability_report(sigma, method)
