"""The 'bdf2' strategy of the run driver: time-accurate, second-order steps of
the coupled system (V solved within the step), with an adaptive step from a
local error estimate (``--rtol``).

Each step solves, by Newton (:meth:`SteadySystem.stepper`, options prefix
``halo_ts_``),

    F(w_{n+1}) + (a0 / h) T(w_{n+1} - w*) = 0,

F the steady residual of :mod:`dolfinx_halo.forms.steady` (V, A, e coupled)
and T its SUPG-consistent time derivative (forms.steady.time_derivative). The
variable-step BDF2 formula with w = h / h_prev has

    a0 = (1 + 2w) / (1 + w),   w* = ((1 + w)^2 w_n - w^2 w_{n-1}) / (1 + 2w);

the first step is backward Euler (a0 = 1, w* = w_n), of length H_START.

Local error (Milne's device). The predictor P is the quadratic through the
last three states, evaluated at t_{n+1}: P - w(t_{n+1}) = -Pi w''' / 6 with
Pi = h (h + h1)(h + h1 + h2); the corrector's error is C w''' with
C = h^3 (1 + w)^2 / (6 w (1 + 2w)) (2 h^3 / 9 at a constant step), so

    LTE = C / (C + Pi / 6) (w_{n+1} - P)       (2/11 of it at a constant step).

(The second step, with two states, takes a linear predictor and the whole
difference: a conservative estimate.) The step is accepted when

    err = max over u in {A, e} of  int |LTE_u| / (rtol int |u| + atol |Omega|)  <= 1

(lumped volume integrals, the norm of the rates: the singular centre of a halo
is integrable in it), and the next step is h min(2, max(0.2, 0.9 err^(-1/3)))
(w <= 2 keeps variable-step BDF2 zero-stable: it is below 1 + sqrt 2). A step
whose Newton solve fails is retried at h / 4.

The answer's time error is estimated by the sum of the accepted local errors
of A (relative, int |LTE_A| / int |A|; the first, backward-Euler step's as
h0^2 |w''| / 2 from the second difference of the first three states): a bound
that ignores the damping of earlier errors. It is the 'time_error' check (dolfinx_halo.checks.TIME_ERROR)
of the run.
"""

import time

import numpy as np
from mpi4py import MPI

from .checks import TIME_ERROR, Check, StepGuard
from .driver import Result, RunState, notify
from .solvers import SolverError
from .timestepping import should_stop

#: the first step (backward Euler), in units of 1 / max(1, Gamma, V0 / h): the initial layer.
#: (demo_merge: 3e-2 against 1e-3 left the merge time unchanged to 1e-5, with 1 or 2 fewer
#: factorisations while the steps grow)
H_START = 3e-2
#: the step-size controller: safety factor, smallest and largest ratio of successive steps
SAFETY, RATIO_MIN, RATIO_MAX = 0.9, 0.2, 2.0
#: the chord iterations of a step stop when the iterate's error, estimated from the correction
#: and the contraction rate (rate / (1 - rate) |dx|; |dx| itself after a factorisation), is this
#: fraction of the error tolerance. (CVODE's 0.1 left solve errors that moved demo_merge's merge
#: time by 0.1 % from one step sequence to the next: 3.4319 against 3.4356 at 0.01 and 3.4358 at
#: 0.001, rtol 1e-3, steps up to 0.04.)
SOLVE_FRACTION = 0.01
#: atol of the error norm, relative to rtol (a uniform field of this size is resolved)
ATOL_FACTOR = 1e-3


class _Fields:
    """The A and e parts of the coupled unknown w: their dofs in w (owned ones) and their
    lumped volume weights (int phi_i), for the L1 norms of the error estimate."""

    def __init__(self, system):
        from .model import lumped_weights

        self.comm = system.model.comm
        self.parts = []
        for i in (1, 2):
            Zi, dofs = system.Z.sub(i).collapse()
            n = Zi.dofmap.index_map.size_local
            self.parts.append((np.asarray(dofs)[:n], lumped_weights(system.model.ops, Zi)))
        self.volume = self.comm.allreduce(float(np.sum(self.parts[0][1])), op=MPI.SUM)

    def l1(self, array):
        """(int |A|, int |e|) of a w-array."""
        local = [float(np.sum(wts * np.abs(array[dofs]))) for dofs, wts in self.parts]
        return self.comm.allreduce(np.array(local), op=MPI.SUM)


def bdf2(model, T, rtol=1e-3, dt=None, observers=(), t0=0.0, step0=0, **_):
    """Adaptive BDF2 steps of the coupled system from t0 to T (see the module
    docstring): status 'completed' (then the check 'time_error'), 'diverged'
    when the step falls below rounding, 'unresolved' when a step breaks
    StepGuard's positivity bound. ``dt``, if given, is the largest step. An observer that
    sets ``stop`` ends the run early (still 'completed'); one whose attribute
    ``max_step`` is set caps the next step (an event it watches is near)."""
    start = time.perf_counter()
    system = model.steady_system()
    solver = system.stepper()
    solver.refactor()  # the parameters may have changed since its last use
    factorised, iterated = solver.factorisations, solver.iterations
    system.load()
    fields = _Fields(system)
    w = system.w.x.array
    p = model.params
    h = H_START / max(1.0, p.Gamma, p.V0 / model.h_min())
    h_max = np.inf if dt is None else dt
    h = min(h, h_max)
    atol = ATOL_FACTOR * rtol
    result = Result("bdf2")
    guard = StepGuard(change=False)  # the error control replaces the change-per-step bound
    observers = [guard, *observers]
    notify(observers, model, RunState(t0, step0, h), start=True)
    history = [(t0, w.copy())]  # (t, w) of the last three accepted states, newest last
    t, step, rejected, estimate = t0, step0, 0, 0.0
    result.status = "completed"
    try:
        while t < T - 1e-12 * max(1.0, T):
            h = min(h, h_max, T - t, *(o.max_step for o in observers if getattr(o, "max_step", None)))
            if not t + h > t:
                raise SolverError(f"step {step + 1} at T = {t:.6g}: dT = {h:.3g} is below the rounding of T")
            shift, target, predictor, factor = _formula(history, t + h)
            w[:] = predictor
            scale = SOLVE_FRACTION * (rtol * fields.l1(w) + atol * fields.volume)
            converged, _ = solver.chord(shift, target, lambda dx, rate: bool(np.all(
                fields.l1(dx) * (1.0 if rate is None else rate / max(1.0 - rate, 1e-3)) <= scale)))
            if not converged:
                w[:] = history[-1][1]
                rejected += 1
                h /= 4.0
                continue
            lte = factor * (w - predictor)
            size = fields.l1(w)
            err_A, err_e = fields.l1(lte) / (rtol * size + atol * fields.volume)
            err = max(err_A, err_e) if len(history) > 1 else 0.0  # the first step: no estimate
            if err > 1.0:
                w[:] = history[-1][1]
                rejected += 1
                h *= max(RATIO_MIN, SAFETY * err ** (-1.0 / 3.0))
                continue
            if len(history) > 1:  # backward Euler's first step: its error is estimated after the next
                estimate += float(fields.l1(lte)[0] / max(size[0], 1e-300))
            if len(history) == 2:  # the first step's error, h0^2 |w''| / 2, from the three states now known
                (t_a, w_a), (t_b, w_b) = history
                h0 = t_b - t_a
                curvature = (w - w_b) / h - (w_b - w_a) / h0
                estimate += float(fields.l1(curvature)[0] * h0 ** 2 / (h0 + h) / max(size[0], 1e-300))
            rates = tuple(fields.l1(w - history[-1][1]) / (h * fields.volume))
            history = [*history[-2:], (t + h, w.copy())]
            t, step = t + h, step + 1
            system.store()
            result.history.append((t, *rates))
            result.rates, result.residual = rates, max(rates)
            notify(observers, model, RunState(t, step, h, rates))
            if should_stop(result, guard, observers, t):
                break
            h *= min(RATIO_MAX, max(RATIO_MIN, SAFETY * max(err, 1e-12) ** (-1.0 / 3.0)))
    except SolverError as err:
        result.status, result.message = "diverged", str(err)
    result.iterations = solver.factorisations - factorised
    if result.status == "completed":
        result.checks["time_error"] = Check(
            "time_error", estimate, TIME_ERROR, bool(estimate <= TIME_ERROR),
            f"the summed local error estimates of A reach {100 * estimate:.2g} %: use --rtol "
            f"<= {rtol * TIME_ERROR / max(estimate, 1e-300):.2g}").as_dict()
    result.t_end, result.steps, result.dt = t, step, h
    result.wall_s = time.perf_counter() - start
    result.message = (result.message + "; " if result.message else "") + \
        f"{step - step0} steps ({rejected} rejected, {solver.iterations - iterated} chord iterations, " \
        f"{result.iterations} factorisations), time error " \
        f"estimate {estimate:.2g}"
    notify(observers, model, RunState(t, step, h, result.rates, final=True))
    return result


def _formula(history, t_new):
    """(shift a0 / h, w*, predictor P, LTE factor) of the step from the newest state
    of ``history`` to ``t_new`` (see the module docstring)."""
    t_n, w_n = history[-1]
    h = t_new - t_n
    if len(history) == 1:  # backward Euler
        return 1.0 / h, w_n, w_n, 1.0
    t_1, w_1 = history[-2]
    h1 = t_n - t_1
    omega = h / h1
    a0 = (1.0 + 2.0 * omega) / (1.0 + omega)
    target = ((1.0 + omega) ** 2 * w_n - omega ** 2 * w_1) / (1.0 + 2.0 * omega)
    if len(history) == 2:  # linear predictor, the whole difference as the estimate
        return a0 / h, target, w_n + omega * (w_n - w_1), 1.0
    t_2, w_2 = history[-3]
    h2 = t_1 - t_2
    # the quadratic through (t_2, w_2), (t_1, w_1), (t_n, w_n) at t_new (Lagrange)
    x, x0, x1, x2 = t_new, t_2, t_1, t_n
    l0 = (x - x1) * (x - x2) / ((x0 - x1) * (x0 - x2))
    l1 = (x - x0) * (x - x2) / ((x1 - x0) * (x1 - x2))
    l2 = (x - x0) * (x - x1) / ((x2 - x0) * (x2 - x1))
    predictor = l0 * w_2 + l1 * w_1 + l2 * w_n
    C = h ** 3 * (1.0 + omega) ** 2 / (6.0 * omega * (1.0 + 2.0 * omega))
    Pi = h * (h + h1) * (h + h1 + h2)
    return a0 / h, target, predictor, C / (C + Pi / 6.0)
