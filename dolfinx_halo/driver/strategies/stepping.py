"""The loop machinery the lagged time-step strategies share (transient, pseudo-time)."""

import time

from ...solvers import SolverError
from ..result import Result, RunState, notify


class Stepper:
    """Takes steps of the model, keeps t, step and the history, tells the observers."""

    def __init__(self, model, result, observers, t0, step0):
        self.model, self.result, self.observers = model, result, observers
        self.t, self.step = t0, step0

    def take(self, h, dt_in_use=None) -> float:
        if not self.t + h > self.t:  # the step is below the rounding of T: the loop would never end
            raise SolverError(f"step {self.step + 1} at T = {self.t:.6g}: dT = {h:.3g} is below the rounding "
                              f"of T (the rates of this case differ by too much; check its parameters)")
        try:
            rates = self.model.time_step.advance(h)
        except SolverError as err:
            raise SolverError(f"step {self.step + 1} at T = {self.t:.6g}: {err}") from err
        self.t += h
        self.step += 1
        self.result.history.append((self.t, *rates))
        self.result.rates, self.result.residual = rates, max(rates)
        notify(self.observers, self.model, RunState(self.t, self.step, dt_in_use or h, rates))
        return max(rates)

    def finish(self, dt, start) -> Result:
        r = self.result
        r.t_end, r.steps, r.dt = self.t, self.step, dt
        r.wall_s = time.perf_counter() - start
        notify(self.observers, self.model, RunState(self.t, self.step, dt, r.rates, final=True))
        return r
