"""The 'pseudo-time' strategy: lagged time steps at a large dT until steady,
certified by a short step.

Steady: the mean absolute rates r_A = |dA/dT|_L1 / |Omega| and r_e both below
``tol`` (the volume L1 norm: A and e are conserved quantities, and the strain
singular at a halo's centre is integrable in it; a max norm never settles).

Certificate: a backward-Euler step of length dT shows the steady residual F only
as (I/dT + J)^-1 F / dT, small at a large dT even far from a steady state; so
once the rates are below tol one more step of the short dT_check
(:func:`~dolfinx_halo.model.timestep.check_step`) is taken, and the state is
steady only if its rates are below tol too; otherwise dT is halved and the loop
goes on. A case's search (``steady_residual``) also asks the steady residual of the
certified state to pass the 'residual' check: while it does not, the rate
tolerance is quartered and the loop goes on (up to TIGHTENINGS times; the residual
at given rates grows with the cells: on the ball at rates 5e-7 it was 5e-6 at 12
cells and 1.4e-5 at 20). dT is also halved when the rates stall (no 30 % decrease of their
minimum over a window of 100 steps: a lagged V-e coupling can lock into a limit
cycle at a singular centre). The budget is T_max in units of 1 / min(1, Gamma)
(or ``max_steps``); a solver failure restarts from the start at dT / 4, up to
``retries`` times.
"""

import time
from dataclasses import dataclass

import numpy as np

from ...model.timestep import check_step, step_size
from ...solvers import SolverError
from ..checks import PSEUDO_TIME_RESIDUAL
from ..result import Result, RunState, notify
from .base import Strategy
from .stepping import Stepper

#: Courant number of a pseudo-time search of a Case (--cfl overrides; Newton's warm start takes the geometry's)
CFL = 4.0
#: how many times a case's search quarters its rate tolerance for the steady residual
TIGHTENINGS = 3
#: steps per window of the stall test, and the decrease it asks for
STALL_WINDOW, STALL_FACTOR = 100, 0.7


@dataclass
class PseudoTime(Strategy):
    """Steps of ``dt`` until both mean rates are below ``tol`` and a check step
    certifies it ('steady'), or the budget is spent ('not_steady'), or every
    retry failed ('diverged')."""

    name = "pseudo-time"
    seeks_steady = True
    dt: float = 1e-2
    tol: float = 1e-6
    T_max: float = 200.0
    max_steps: int | None = None
    retries: int = 2
    #: the limit of the steady residual a certified state must also meet (None: rates only)
    steady_residual: float | None = None

    @classmethod
    def from_options(cls, options, model, start="uniform", dt=None) -> "PseudoTime":
        return cls(dt=dt or options.dt or step_size(model, options.cfl or CFL), tol=options.tol, T_max=options.T_max,
                   max_steps=options.max_steps, steady_residual=PSEUDO_TIME_RESIDUAL)

    def solve(self, model, observers=(), t0=0.0, step0=0) -> Result:
        start = time.perf_counter()
        initial = model.snapshot()
        t_stop = t0 + self.T_max / min(1.0, float(model.c.Gamma.value))
        dt = self.dt
        for attempt in range(self.retries + 1):
            result = Result(self.name, tolerance=self.tol)
            notify(observers, model, RunState(t0, step0, dt), start=True)
            stepper = Stepper(model, result, observers, t0, step0)
            try:
                dt = self._certified_loop(model, stepper, dt, t_stop, step0)
                break
            except SolverError as err:
                result.status, result.message = "diverged", str(err)
                if attempt == self.retries:
                    break
                model.restore(initial)
                dt /= 4
        if result.status == "not_steady":
            result.add_message(f"mean rates |dA/dT| = {result.rates[0]:.3g}, |de/dT| = {result.rates[1]:.3g} are "
                               f"above tol = {self.tol:g} at T = {stepper.t:g} (T_max = {self.T_max:g} / "
                               f"min(1, Gamma), {stepper.step} steps)")
        return stepper.finish(dt, start)

    def _certified_loop(self, model, stepper, dt, t_stop, step0):
        result, tol = stepper.result, self.tol
        window, tightened = [], 0
        while stepper.t < t_stop - 1e-12 * max(1.0, t_stop):
            residual = stepper.take(min(dt, t_stop - stepper.t), dt)
            if self.max_steps is not None and stepper.step - step0 >= self.max_steps:
                break
            if residual < tol:
                dt_check = check_step(model)
                if dt > dt_check:
                    if stepper.t >= t_stop:  # no time left for the check step
                        break
                    stepper.take(dt_check, dt)
                result.check_rates = tuple(result.rates)
                if max(result.check_rates) < tol:
                    if self.steady_residual is not None and tightened < TIGHTENINGS:
                        residual = model.steady_system().relative_residual()
                        if residual > self.steady_residual:
                            tol, tightened = tol / 4, tightened + 1
                            result.add_message(f"steady residual {residual:.2g} above {self.steady_residual:g} at "
                                               f"rates {max(result.check_rates):.2g}: rates to {tol:.2g}")
                            continue
                    result.status = "steady"
                    return dt
                dt, window = max(dt / 2, dt_check), []
                continue
            window.append(residual)
            if len(window) == 2 * STALL_WINDOW:
                if min(window[STALL_WINDOW:]) > STALL_FACTOR * min(window[:STALL_WINDOW]):
                    dt = min(dt, max(dt / 2, check_step(model)))  # never below dT_check, never up
                window = window[STALL_WINDOW:]
        if _growing(result):
            result.message = ("the rates grow: the lagged velocity-strain coupling may be too stiff for this dT; "
                              "try a smaller --dt, or --solver newton")
        return dt


def _growing(result):
    h = np.array([max(r[1:]) for r in result.history[-200:]])
    return len(h) > 10 and h[-1] > 2 * h.min()
