"""The 'transient' strategy: time-accurate lagged backward-Euler steps of dT up
to T (:class:`dolfinx_halo.model.timestep.TimeStep`: V from the force balance,
then A and e), guarded every step (:class:`..trackers.StepGuard`).

It owns two checks: 'time_step' (fewer than MIN_STEPS steps do not resolve a
transient) and, on geometries where a rerun is cheap (radial), 'time_error':
the same run again at 2 dT from the same start; the two answers differ (in
int |A| and in the peak of A) by about the error of the answer at dT, which
must be at most TIME_ERROR.
"""

import time
from dataclasses import dataclass

import numpy as np
from mpi4py import MPI

from ...evaluation import global_extremum
from ...model.timestep import step_size
from ...solvers import SolverError
from ..checks import TIME_ERROR, Check
from ..policy import policy_for
from ..result import Result, RunState, notify
from ..trackers import MIN_STEPS, StepGuard, stop_here
from .base import Strategy
from .stepping import Stepper

#: Courant number of the default time-accurate step
CFL = 1.0


@dataclass
class Transient(Strategy):
    """Steps of ``dt`` (the last one shortened) from t0 to ``T``: status
    'completed', 'diverged' if a solve fails, 'unresolved' when a step breaks
    StepGuard's bounds (the run stops there) or a check fails. A tracker that
    sets ``stop`` ends the run early, still 'completed', t_end the time it
    stopped. ``time_accuracy``: the 'time_error' check where the geometry
    reruns cheaply."""

    name = "transient"
    dt: float = 1e-2
    T: float = 1.0
    time_accuracy: bool = True

    @classmethod
    def from_options(cls, options, model, start="uniform", dt=None) -> "Transient":
        return cls(dt=dt or options.dt or step_size(model, options.cfl or CFL), T=options.T)

    def solve(self, model, observers=(), t0=0.0, step0=0) -> Result:
        start_state = model.snapshot() if self.time_accuracy and policy_for(model.geometry).reruns_for_time_accuracy else None
        result = self._march(model, observers, t0, step0)
        if (start_state is not None and result.status == "completed" and not result.checks
                and np.isclose(result.t_end, self.T)):
            result.checks["time_error"] = self._time_error(model, start_state, t0, step0).as_dict()
        return result

    def _march(self, model, observers, t0, step0):
        dt, T = self.dt, self.T
        result = Result(self.name)
        start = time.perf_counter()
        observers = [StepGuard(), *observers]
        notify(observers, model, RunState(t0, step0, dt), start=True)
        stepper = Stepper(model, result, observers, t0, step0)
        try:
            result.status = "completed"
            while stepper.t < T - 1e-12 * max(1.0, T):
                stepper.take(min(dt, T - stepper.t), dt)
                if stop_here(result, observers, stepper.t):
                    break
            if result.status == "completed" and stepper.step < MIN_STEPS:  # a resumed run's steps count too
                result.checks["time_step"] = Check(
                    "time_step", stepper.step, MIN_STEPS, False,
                    f"{stepper.step} step(s) of dT = {dt:.3g} to T = {T:g} do not resolve the transient: "
                    f"use --dt <= {T / (4 * MIN_STEPS):.3g}").as_dict()
        except SolverError as err:
            result.status, result.message = "diverged", str(err)
        return stepper.finish(dt, start)

    def _time_error(self, model, start, t0, step0):
        """The same run from ``start`` at 2 dt (no observers), its final A against
        the model's, relative in int |A| and in the peak of A; the model keeps
        its own final state."""
        final = model.snapshot()
        peak, _ = global_extremum(model.A, "max")
        fine = model.A.x.array.copy()
        model.restore(start)
        coarse = Transient(2.0 * self.dt, self.T, time_accuracy=False)._march(model, (), t0, step0)
        n = model.Q.dofmap.index_map.size_local
        weights = model.functionals.node_weights()[:n]
        diff = model.comm.allreduce(float(np.sum(weights * np.abs(model.A.x.array[:n] - fine[:n]))), op=MPI.SUM)
        size = model.comm.allreduce(float(np.sum(weights * np.abs(fine[:n]))), op=MPI.SUM)
        coarse_peak, _ = global_extremum(model.A, "max")
        model.restore(final)
        dt = self.dt
        if coarse.status != "completed" or coarse.checks:
            why = ", ".join(coarse.checks) or coarse.message
            return Check("time_error", np.inf, TIME_ERROR, False,
                         f"the same run at 2 dT = {2 * dt:.3g} fails ({why}): the answer at dT = {dt:.3g} is "
                         f"not backed; use --dt <= {dt / 2:.3g}")
        error = max(diff / max(size, 1e-300), abs(coarse_peak - peak) / max(abs(peak), 1e-300))
        return Check("time_error", error, TIME_ERROR, bool(error <= TIME_ERROR),
                     f"the answer changes by {100 * error:.2g} % when dT = {dt:.3g} is doubled: not resolved in "
                     f"time; use --dt <= {0.5 * dt * TIME_ERROR / max(error, 1e-300):.3g}")
