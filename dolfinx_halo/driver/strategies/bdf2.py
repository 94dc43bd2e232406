"""The 'bdf2' strategy: time-accurate, second-order steps of the coupled system
(V solved within the step), the step adapted to a local error estimate (``--rtol``).

Each step solves F(w_{n+1}) + (a0 / h) T(w_{n+1} - w*) = 0 by chord iterations
(:meth:`SteadySystem.time_step_solver`, prefix ``halo_ts_``), F the steady
residual of :mod:`dolfinx_halo.forms.steady` and T its SUPG-consistent time
derivative. Variable-step BDF2 with w = h / h_prev:

    a0 = (1 + 2w) / (1 + w),   w* = ((1 + w)^2 w_n - w^2 w_{n-1}) / (1 + 2w);

the first step is backward Euler (a0 = 1, w* = w_n), of length H_START.

Local error (Milne's device): the predictor P is the quadratic through the
last three states at t_{n+1}, P - w(t_{n+1}) = -Pi w''' / 6 with
Pi = h (h + h1)(h + h1 + h2); the corrector's error is C w''' with
C = h^3 (1 + w)^2 / (6 w (1 + 2w)), so LTE = C / (C + Pi / 6) (w_{n+1} - P)
(2/11 of it at a constant step; the second step, with a linear predictor, takes
the whole difference). A step is accepted when

    err = max over u in {A, e} of  int |LTE_u| / (rtol int |u| + atol |Omega|)  <= 1

(lumped volume integrals), and the next is h min(2, max(0.2, 0.9 err^(-1/3)))
(ratios <= 2 keep variable-step BDF2 zero-stable). A step whose solve fails is
retried at h / 4. The strategy's check 'time_error' is the sum of the accepted
local errors of A (relative; the first step's as h0^2 |w''| / 2 from the first
three states): a bound that ignores the damping of earlier errors.
"""

import time
from dataclasses import dataclass

import numpy as np
from mpi4py import MPI

from ...model.functionals import lumped_weights
from ...solvers import SolverError
from ..checks import TIME_ERROR, Check
from ..result import Result, RunState, notify
from ..trackers import StepGuard, step_cap, stop_here
from .base import Strategy

#: the first step (backward Euler), in units of 1 / max(1, Gamma, V0 / h): the initial layer
H_START = 3e-2
#: the step-size controller: safety factor, smallest and largest ratio of successive steps
SAFETY, RATIO_MIN, RATIO_MAX = 0.9, 0.2, 2.0
#: the chord iterations of a step stop when the iterate's error, estimated from the correction
#: and the contraction rate, is this fraction of the error tolerance (docs/numerics.md)
SOLVE_FRACTION = 0.01
#: atol of the error norm, relative to rtol (a uniform field of this size is resolved)
ATOL_FACTOR = 1e-3


class _Fields:
    """The A and e parts of the coupled unknown w: their owned dofs in w and their
    lumped volume weights, for the L1 norms of the error estimate."""

    def __init__(self, system):
        self.comm = system.model.comm
        self.parts = []
        for i in (1, 2):
            Zi, dofs = system.Z.sub(i).collapse()
            n = Zi.dofmap.index_map.size_local
            self.parts.append((np.asarray(dofs)[:n], lumped_weights(system.model.ops, Zi)))
        self.volume = self.comm.allreduce(float(np.sum(self.parts[0][1])), op=MPI.SUM)

    def l1(self, array) -> np.ndarray:
        """(int |A|, int |e|) of a w-array."""
        local = [float(np.sum(wts * np.abs(array[dofs]))) for dofs, wts in self.parts]
        return self.comm.allreduce(np.array(local), op=MPI.SUM)


@dataclass
class BDF2(Strategy):
    """Adaptive BDF2 steps of the coupled system from t0 to ``T`` at ``rtol``
    (see the module docstring); ``dt``, if given, is the largest step.
    'completed' (with the check 'time_error'), 'diverged' when the step falls
    below rounding, 'unresolved' when StepGuard stops it. Trackers may stop it
    early (still 'completed') or cap its next step (``max_step``)."""

    name = "bdf2"
    T: float = 1.0
    rtol: float = 1e-3
    dt: float | None = None
    #: False: no StepGuard (the probe of dolfinx_halo.driver.probe follows a collapse past undershoots)
    guard: bool = True

    @classmethod
    def from_options(cls, options, model, start="uniform", dt=None) -> "BDF2":
        return cls(T=options.T, rtol=options.rtol, dt=options.dt)  # its own steps: --dt is the largest

    def solve(self, model, observers=(), t0=0.0, step0=0) -> Result:
        start = time.perf_counter()
        system = model.steady_system()
        solver = system.time_step_solver()
        solver.refactor()  # the parameters may have changed since its last use
        factorised, iterated = solver.factorisations, solver.iterations
        system.load()
        fields = _Fields(system)
        w = system.w.x.array
        p = model.params
        rtol, T = self.rtol, self.T
        h_max = np.inf if self.dt is None else self.dt
        h = min(H_START / max(1.0, p.Gamma, p.V0 / model.h_min()), h_max)
        atol = ATOL_FACTOR * rtol
        result = Result(self.name)
        if self.guard:  # the error control bounds the change per step
            observers = [StepGuard(change=False), *observers]
        notify(observers, model, RunState(t0, step0, h), start=True)
        history = [(t0, w.copy())]  # (t, w) of the last three accepted states, newest last
        t, step, rejected, estimate = t0, step0, 0, 0.0
        result.status = "completed"
        try:
            while t < T - 1e-12 * max(1.0, T):
                h = min(h, h_max, T - t, step_cap(observers))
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
                err = max(fields.l1(lte) / (rtol * size + atol * fields.volume)) if len(history) > 1 else 0.0
                if err > 1.0:
                    w[:] = history[-1][1]
                    rejected += 1
                    h *= max(RATIO_MIN, SAFETY * err ** (-1.0 / 3.0))
                    continue
                estimate += _error_share(fields, history, w, lte, size, h)
                rates = tuple(fields.l1(w - history[-1][1]) / (h * fields.volume))
                history = [*history[-2:], (t + h, w.copy())]
                t, step = t + h, step + 1
                system.store()
                result.history.append((t, *rates))
                result.rates, result.residual = rates, max(rates)
                notify(observers, model, RunState(t, step, h, rates))
                if stop_here(result, observers, t):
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
        result.add_message(f"{step - step0} steps ({rejected} rejected, {solver.iterations - iterated} chord "
                           f"iterations, {result.iterations} factorisations), time error estimate {estimate:.2g}")
        notify(observers, model, RunState(t, step, h, result.rates, final=True))
        return result


def _error_share(fields, history, w, lte, size, h):
    """The accepted step's share of the 'time_error' estimate (relative L1 of A):
    its local error; after the second step also the first (backward-Euler)
    step's, h0^2 |w''| / 2 from the three states now known."""
    share = 0.0
    if len(history) > 1:
        share += float(fields.l1(lte)[0] / max(size[0], 1e-300))
    if len(history) == 2:
        (t_a, w_a), (t_b, w_b) = history
        h0 = t_b - t_a
        curvature = (w - w_b) / h - (w_b - w_a) / h0
        share += float(fields.l1(curvature)[0] * h0 ** 2 / (h0 + h) / max(size[0], 1e-300))
    return share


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
