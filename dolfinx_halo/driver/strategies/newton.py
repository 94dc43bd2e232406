"""The 'newton' strategy: a steady state of the coupled equations F(V, A, e) = 0
(:mod:`dolfinx_halo.forms.steady`) by Newton's method, and its linear stability.

Convergence is the relative residual |F(w)| / |F(w_0)|, w_0 the uniform state
at the same parameters (SteadySystem.reference_norm): a fixed scale per case.

Globalisation. From the current state (a converged neighbour, a checkpoint)
plain Newton with a backtracking line search is tried first; if it fails, or
from the uniform state, the globalisation methods of the driver's policy (driver/policy.py) in turn:
'ptc' (pseudo-transient continuation from the uniform state, then Newton from
its best iterate), 'pseudo-time' (the certified time loop from the uniform
state to rates WARM_TOL when it comes first, as on meshes; to 1e-6 as the last
resort of the radial case, where PTC can miss a sharp ridge; then Newton) and
'coarse' (grid sequencing on 2D meshes: the steady state of the mesh of
1 / COARSENING of the cells, found by these same methods, moved across and
solved by Newton; not below COARSE_CELLS): :mod:`.sequencing`.

A state is certified by Newton's residual, never by the rates. Where the
residual stalls at its rounding floor above tol but below FLOOR_TOL (fine radial
meshes), the state is certified by the Newton correction being at rounding
(NewtonSolver.solve); the residual check then takes that floor as its limit.
"""

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...centre import centre_report
from ...model.timestep import step_size
from ...solvers import SolverError
from ...solvers.stability import growth_rates, stability_report
from ..policy import policy_for
from ..result import Result, RunState, notify
from . import sequencing
from .base import Strategy
from .pseudo_time import PseudoTime

#: first PTC step, in units of 1 / max(1, Gamma)
PTC_DT0 = 0.2
#: mean rates at which a pseudo-time warm start hands over to Newton (demo_merge's small
#: square: 1e-3 took 362 steps + 3 iterations, 8.9 s; 1e-2 212 + 5, 6.1 s; 3e-2 failed)
WARM_TOL = 1e-2
#: a relative residual below this that stalls is tested for the rounding floor
FLOOR_TOL = 1e-7


@dataclass
class Newton(Strategy):
    """Newton from ``initial`` ('uniform', or 'current': the model's state
    first, then, with ``fallback``, the uniform state by the ``globalisation``
    methods, default the geometry's); 'steady' when |F| / |F(w_0)| <= ``tol``.
    ``stability``: the growth rates of a state that passes its checks."""

    name = "newton"
    seeks_steady = True
    time_series = False
    resolves_centre = True
    tol: float = 1e-10
    initial: str = "uniform"
    fallback: bool = True
    stability: bool = True
    max_ptc: int = 300
    pseudo_time_steps: int = 20_000
    cfl: float | None = None
    globalisation: tuple | None = None
    dt0: float | None = None
    centre_regime: bool = True  # the inner end's traction follows the solved centre's regime
    #: from the given state, PTC from it when Newton from it fails (a state moved to a finer mesh,
    #: a probe's settled state: near a solution that plain Newton misses)
    ptc_from_current: bool = False

    @classmethod
    def from_options(cls, options, model, start="uniform", dt=None) -> "Newton":
        # a solved state (a refinement's) is certified by Newton from it: no time loop to fall back on
        steps = 0 if start == "solved" else 20_000 if options.max_steps is None else options.max_steps
        return cls(tol=options.newton_tol, initial="uniform" if start == "uniform" else "current",
                   stability=options.stability, cfl=options.cfl, pseudo_time_steps=steps)

    def residual_limit(self, result) -> float:
        return max(self.tol, result.residual_limit or 0.0)

    def measured_residual(self, result) -> float | None:
        return result.residual if result.steady else None

    def finish(self, model, result) -> None:
        if self.stability and result.steady:
            t = time.perf_counter()
            result.stability = linear_stability(model)
            result.stability["wall_s"] = time.perf_counter() - t

    def solve(self, model, observers=(), t0=0.0, step0=0) -> Result:
        system = model.steady_system()
        solver = system.solver
        start = time.perf_counter()
        result = Result(self.name, t_end=t0, steps=0, tolerance=self.tol)
        notify(observers, model, RunState(t0, step0, 0.0), start=True)
        ref = system.reference_norm()
        tols = self.tol * ref, max(FLOOR_TOL, self.tol) * ref  # (|F| target, the floor tested for a stall)
        how: Any  # the attempts (a list of phrases), then joined into the message
        converged: bool | np.bool_  # as NewtonSolver.solve and the globalisation methods return it
        converged, norm, how = False, np.inf, []
        methods = self.globalisation or policy_for(model.geometry).newton_globalisation(model.geometry)
        try:
            if self.initial == "current":
                system.load()
                converged, its, norm = solver.solve(*tols)
                result.iterations += its
                how.append(f"Newton from the given state, {its} iterations")
                if not converged and self.ptc_from_current:
                    converged, norm, words = self._ptc(model, tols, ref, result, observers, t0, step0, start="current")
                    how.append(words + ("" if converged else f" (relative residual {norm / ref:.2g})"))
            if not converged and (self.fallback or self.initial != "current"):
                for method in methods:
                    if method == "coarse":
                        if not sequencing.coarse_applies(model):
                            continue
                        converged, norm, words = sequencing.coarse(self, model, tols, result)
                    elif method == "via-uniform":
                        converged, norm, words = sequencing.via_uniform(self, model, tols, result)
                    elif method == "deepen":
                        converged, norm, words = sequencing.deepen(self, model, tols, result)
                    elif method == "ptc":
                        converged, norm, words = self._ptc(model, tols, ref, result, observers, t0, step0)
                    elif self.pseudo_time_steps:
                        # a warm start, unless PTC failed before it (the radial last resort)
                        tol = 1e-6 if "ptc" in methods[:methods.index(method)] else WARM_TOL
                        converged, norm, words = self._after_pseudo_time(model, tols, tol, result, observers)
                    else:
                        continue
                    how.append(words + ("" if converged else f" (relative residual {norm / ref:.2g})"))
                    if converged:
                        break
            if converged and self.centre_regime and model.geometry.inner_end is not None:
                converged, norm, words = self._centre_regime(model, tols, result, norm)
                if words:
                    how[-1] = f"{how[-1]}, then {words}" if how else words
        except SolverError as err:
            result.status, result.message = "diverged", str(err)
        how = "; failed, then ".join(how)
        result.residual_abs, result.residual = float(norm), float(norm / ref) if ref > 0 else float(norm)
        result.newton_iterations = result.iterations
        result.steps = step0 + result.iterations + result.steps
        result.wall_s = time.perf_counter() - start  # the solve; the eigenvalues have their own wall_s
        if converged:
            system.store()
            result.status, result.message = "steady", how
            if solver.floor is not None and result.residual > self.tol:  # certified by the correction
                result.residual_limit = result.residual
                result.message += (f" (converged to rounding: residual floor {result.residual:.2g} above tol "
                                   f"{self.tol:g}, Newton correction {solver.floor:.1g} of |w|)")
        elif result.status != "diverged":
            finite = bool(np.isfinite(norm))
            result.status = "not_steady" if finite else "diverged"
            result.message = (f"{how}: relative residual {result.residual:.3g} above tol {self.tol:g}" if finite
                              else f"{how}: non-finite residual")
            if finite:
                system.store()  # the last iterate, for inspection; the status says what it is
        notify(observers, model, RunState(t0, result.steps, 0.0, residual=result.residual, final=True))
        return result

    def _centre_regime(self, model, tols, result, norm):
        """The inner end's traction follows the centre's regime: where the solved
        flow is the myosin-driven one (V ~ r^(1 - d/2), dolfinx_halo.centre), the
        traction is set to that law and Newton goes on from the state; if it
        fails, the stagnation law and the state are restored."""
        system, c, d = model.steady_system(), model.c, model.geometry.dim
        system.store()  # the solved state into the model's fields, also the one restored on failure
        regime = None
        profile = model.geometry.profile(model.state())
        if model.comm.rank == 0:
            regime = centre_report(profile, model.params, d)["regime"]
        wanted = 1.0 - d / 2.0 if model.comm.bcast(regime, root=0) == "myosin" else 1.0
        if np.isclose(float(c.inner_exponent.value), wanted):
            return True, norm, ""
        before = float(c.inner_exponent.value)
        c.inner_exponent.value = wanted
        converged, its, new_norm = system.solver.solve(*tols)
        result.iterations += its
        if converged:
            return True, new_norm, f"the inner end's traction to the myosin law V ~ r^{wanted:g}, {its} iterations"
        c.inner_exponent.value = before
        system.load()
        return True, norm, f"the myosin law at the inner end failed ({its} iterations): the stagnation law kept"

    def _ptc(self, model, tols, ref, result, observers, t0, step0, start="uniform"):
        """PTC from the uniform state (or, ``start`` 'current', the model's), then Newton
        from its best iterate."""
        system = model.steady_system()
        if start == "uniform":
            model.set_initial_state()
        system.load()
        dt0 = self.dt0 or PTC_DT0 / max(1.0, float(model.c.Gamma.value))

        def heard(step, dt, r) -> None:
            notify(observers, model, RunState(t0, step0 + result.iterations + step, dt, residual=r / ref))

        converged, steps, norm = system.solver.ptc(tols[0], dt0, max_steps=self.max_ptc, observer=heard,
                                                   floor_atol=tols[1])
        result.iterations += steps
        words = f"PTC from the {'uniform' if start == 'uniform' else 'given'} state, {steps} steps"
        if not converged and np.isfinite(norm):
            converged, its, norm = system.solver.solve(*tols)
            result.iterations += its
            words += f", then Newton from its best iterate, {its} iterations"
        return converged, norm, words

    def _after_pseudo_time(self, model, tols, tol, result, observers):
        """Pseudo-time steps from the uniform state until the mean rates are below
        ``tol`` (or the step budget), then Newton from where they end; the
        observers hear the time steps, not their start or end (this run has its own)."""
        model.set_initial_state()
        cfl = self.cfl or policy_for(model.geometry).pseudo_time_cfl
        search = PseudoTime(dt=step_size(model, cfl), tol=tol, max_steps=self.pseudo_time_steps, retries=1)
        pt = search.solve(model, [_StepsOnly(o) for o in observers])
        result.t_end = pt.t_end
        result.steps += pt.steps
        words = f"{pt.steps} pseudo-time steps (rates to {tol:g}: {pt.status})"
        if pt.status == "diverged":
            return False, np.inf, words
        system = model.steady_system()
        system.load()
        converged, its, norm = system.solver.solve(*tols)
        result.iterations += its
        return converged, norm, words + f", then Newton, {its} iterations"


class _StepsOnly:
    """An observer that hears the steps of an inner time loop, not its start or end."""

    def __init__(self, observer):
        self.observer = observer

    def __call__(self, model, state):
        if not state.final:
            self.observer(model, state)


def linear_stability(model, nev=12) -> dict[str, Any]:
    """Growth rates of small perturbations of the model's steady state (the
    'stability' entry of summary.json; see dolfinx_halo.solvers.stability), on
    the mesh the driver's policy says (Policy.growth_rates_on: a graded radial state
    moved to the uniform mesh and solved there again)."""
    on = policy_for(model.geometry).growth_rates_on(model.geometry)
    if on != model.geometry:
        moved = model.companion(on)
        model.geometry.transfer(model, moved)
        if Newton(initial="current", fallback=False, stability=False).solve(moved).status != "steady":
            return {"computed": False, "reason": f"no steady state on the {on.mesh_kind} mesh for the eigenvalues"}
        report = linear_stability(moved, nev)
        report["mesh"] = on.mesh_kind
        return report
    system = model.steady_system()
    system.load()
    J = system.solver.jacobian()
    try:
        sigma, method = growth_rates(J, system.mass_matrix(), nev=nev, banded=model.geometry.banded)
    except Exception as err:  # SLEPc failures are reported, not fatal: the state stands
        return {"computed": False, "reason": f"eigenvalue solve failed: {err}"}
    return stability_report(sigma, method)


def certify_current(model, tol: float) -> bool:
    """Newton (PTC first) from the state ``model`` holds, no fallback, no stability: whether it
    certifies a steady state there (the probe's and the march's settled states go on this way)."""
    return Newton(tol=tol, initial="current", fallback=False, stability=False, ptc_from_current=True).run(
        model, check=False).found
