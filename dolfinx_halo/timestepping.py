"""Time stepping: the step-size rule and two strategies of the run driver
(:mod:`dolfinx_halo.driver`) built on :meth:`Model.advance`:

* :func:`march`        time-accurate steps of dT up to T ('transient');
* :func:`pseudo_time`  steps until steady, with a certificate ('pseudo-time').

The loops know nothing about files: observers (see :mod:`dolfinx_halo.output`)
are called after every step and decide from their own schedules what to do.

Steady state. The run is steady when the mean absolute rates

    r_A = |dA/dT|_L1 / |Omega|,   r_e = |de/dT|_L1 / |Omega|

both fall below ``tol``. The volume L1 norm is the natural one here: A and e
are conserved quantities, and in the halo regime the strain is singular at the
centre (e ~ R^-k with k < d, integrable) and e(0, T) keeps growing for a long
time, so a max norm on de/dT never settles, while the L1 rate of the singular
part decays like the volume h^d of the cells it lives in. Testing A alone can
call a state steady long before e settles, so both are tested.

Certificate. A backward-Euler step of length dT measures the steady residual
F only as (I/dT + J)^(-1) F / dT, which is small at a large pseudo-time step
even far from a steady state. So when the rates fall below ``tol``, one more
step of the short dT_check = h / max(V0, |V|) (Courant number 1, and at most
0.1 / max(1, Gamma)) is taken: its rates measure F itself, and the state is
steady (certified) only if they are below ``tol`` too. Otherwise the
pseudo-time step is halved and the loop goes on. The step is also halved when
the rates stall (no 30 % decrease of their minimum over a window of 100
steps): a lagged V-e coupling can lock into a limit cycle at the singular
centre at a large dT that disappears at a smaller one.

Budget. A steady search gives up at T_max, counted in units of the slowest
decay time 1 / min(1, Gamma) (a network that disassembles slowly needs a
longer pseudo-time to settle), or after ``max_steps`` steps. After a solver
failure (non-finite values) it starts again from where it started at a 4
times shorter step, up to ``retries`` times.
"""

import time

import numpy as np
from mpi4py import MPI

from .checks import MIN_STEPS, TIME_ERROR, Check, StepGuard
from .driver import Result, RunState, notify
from .solvers import SolverError


def step_size(model, cfl=1.0):
    """dT = cfl * h_min / max(V0, max|V|): a Courant number ``cfl`` for the
    fastest flow (the boundary speed V0 unless myosin speeds the flow up)."""
    speed = max(float(model.c.V0.value), model.max_speed())
    return cfl * model.h_min() / speed


def check_step(model):
    """dT_check of the steady-state certificate (see the module docstring)."""
    return min(step_size(model, 1.0), 0.1 / max(1.0, float(model.c.Gamma.value)))


#: steps per window of the stall test, and the decrease it asks for
STALL_WINDOW, STALL_FACTOR = 100, 0.7


class _Stepper:
    """Takes steps of the model, keeps t, step and the history, tells the observers."""

    def __init__(self, model, result, observers, t0, step0):
        self.model, self.result, self.observers = model, result, observers
        self.t, self.step = t0, step0

    def take(self, h, dt_in_use=None):
        if not self.t + h > self.t:  # the step is below the rounding of T: the loop would never end
            raise SolverError(f"step {self.step + 1} at T = {self.t:.6g}: dT = {h:.3g} is below the rounding "
                              f"of T (the rates of this case differ by too much; check its parameters)")
        try:
            rates = self.model.advance(h)
        except SolverError as err:
            raise SolverError(f"step {self.step + 1} at T = {self.t:.6g}: {err}") from err
        self.t += h
        self.step += 1
        self.result.history.append((self.t, *rates))
        self.result.rates, self.result.residual = rates, max(rates)
        notify(self.observers, self.model, RunState(self.t, self.step, dt_in_use or h, rates))
        return max(rates)

    def finish(self, dt, start):
        r = self.result
        r.t_end, r.steps, r.dt = self.t, self.step, dt
        r.wall_s = time.perf_counter() - start
        notify(self.observers, self.model, RunState(self.t, self.step, dt, r.rates, final=True))
        return r


def should_stop(result, guard, observers, t):
    """After a time-accurate step: True when the StepGuard failed (the result
    'unresolved', with its check) or an observer set ``stop`` (the message
    says who)."""
    if guard.stop:
        result.status, result.message = "unresolved", guard.failure
        result.checks = {guard.check.name: guard.check.as_dict()}
        return True
    stopper = next((o for o in observers if getattr(o, "stop", False)), None)
    if stopper is not None:
        result.message = f"stopped at T = {t:.6g} by {type(stopper).__name__}"
        return True
    return False


def march(model, dt, T, observers=(), t0=0.0, step0=0, **_):
    """Steps of ``dt`` (the last one shortened) from t0 to T: status
    'completed', or 'diverged' if a solve fails, or 'unresolved' when a step
    breaks the bounds of :class:`~dolfinx_halo.checks.StepGuard` (the run
    stops there). An observer that sets its
    attribute ``stop`` (a tracker: 'the event I watch has happened') ends the
    run early, still 'completed', with t_end the time it stopped."""
    result = Result("transient")
    start = time.perf_counter()
    guard = StepGuard()  # bounds of every step (dolfinx_halo.checks)
    observers = [guard, *observers]
    notify(observers, model, RunState(t0, step0, dt), start=True)
    stepper = _Stepper(model, result, observers, t0, step0)
    try:
        result.status = "completed"
        while stepper.t < T - 1e-12 * max(1.0, T):
            stepper.take(min(dt, T - stepper.t), dt)
            if should_stop(result, guard, observers, stepper.t):
                break
        if result.status == "completed" and stepper.step < MIN_STEPS:  # the run's steps, a resumed run's too
            check = Check("time_step", stepper.step, MIN_STEPS, False,
                          f"{stepper.step} step(s) of dT = {dt:.3g} to T = {T:g} do not resolve the "
                          f"transient: use --dt <= {T / (4 * MIN_STEPS):.3g}")
            result.status, result.message = "unresolved", f"time_step: {check.fix}"
            result.checks = {"time_step": check.as_dict()}
    except SolverError as err:
        result.status, result.message = "diverged", str(err)
    return stepper.finish(dt, start)


def pseudo_time(model, dt, tol=1e-6, T_max=200.0, max_steps=None, observers=(), t0=0.0, step0=0,
                retries=2, **_):
    """Steps until both mean rates are below ``tol`` and a check step
    certifies it (status 'steady'), or the budget is spent ('not_steady'), or
    every retry failed ('diverged'); see the module docstring."""
    start = time.perf_counter()
    initial = model.snapshot()
    t_stop = t0 + T_max / min(1.0, float(model.c.Gamma.value))
    for attempt in range(retries + 1):
        result = Result("pseudo-time")
        notify(observers, model, RunState(t0, step0, dt), start=True)
        stepper = _Stepper(model, result, observers, t0, step0)
        try:
            dt = _certified_loop(model, stepper, dt, tol, t_stop, max_steps, step0)
            break
        except SolverError as err:
            result.status, result.message = "diverged", str(err)
            if attempt == retries:
                break
            model.restore(initial)
            dt /= 4
    return stepper.finish(dt, start)


def _certified_loop(model, stepper, dt, tol, t_stop, max_steps, step0):
    result = stepper.result
    window = []
    while stepper.t < t_stop - 1e-12 * max(1.0, t_stop):
        residual = stepper.take(min(dt, t_stop - stepper.t), dt)
        if max_steps is not None and stepper.step - step0 >= max_steps:
            break
        if residual < tol:
            dt_check = check_step(model)
            if dt > dt_check:
                if stepper.t >= t_stop:  # no time left for the check step
                    break
                stepper.take(dt_check, dt)
            result.check_rates = tuple(result.rates)
            if max(result.check_rates) < tol:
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


def time_accuracy(model, start, t0, step0, T, dt):
    """The 'time_error' Check of a transient run that reached T from the
    snapshot ``start`` at t0 with steps of dt: the same run again at 2 dt (no
    observers), its final A against the model's, relative in int |A| and in
    the peak of A (backward Euler is first order: the difference is about the
    error of the answer at dt). The model keeps its own final state."""
    from .evaluation import global_extremum

    final = model.snapshot()
    peak, _ = global_extremum(model.A, "max")
    fine = model.A.x.array.copy()
    model.restore(start)
    coarse = march(model, 2.0 * dt, T, t0=t0, step0=step0)
    n = model.Q.dofmap.index_map.size_local
    weights = model.node_weights()[:n]
    diff = model.comm.allreduce(float(np.sum(weights * np.abs(model.A.x.array[:n] - fine[:n]))), op=MPI.SUM)
    size = model.comm.allreduce(float(np.sum(weights * np.abs(fine[:n]))), op=MPI.SUM)
    coarse_peak, _ = global_extremum(model.A, "max")
    model.restore(final)
    if coarse.status != "completed":
        return Check("time_error", np.inf, TIME_ERROR, False,
                     f"the same run at 2 dT = {2 * dt:.3g} is {coarse.status} ({coarse.message}): the answer at "
                     f"dT = {dt:.3g} is not backed; use --dt <= {dt / 2:.3g}")
    error = max(diff / max(size, 1e-300), abs(coarse_peak - peak) / max(abs(peak), 1e-300))
    return Check("time_error", error, TIME_ERROR, bool(error <= TIME_ERROR),
                 f"the answer changes by {100 * error:.2g} % when dT = {dt:.3g} is doubled: not resolved in "
                 f"time; use --dt <= {0.5 * dt * TIME_ERROR / max(error, 1e-300):.3g}")
