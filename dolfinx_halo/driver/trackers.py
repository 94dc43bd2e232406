"""Trackers: observers that decide when a time-accurate run stops (as py-pde's
trackers do). The loops of the strategies call every observer after each step
(``obs(model, state)``); a tracker may set

* ``stop``      end the run here (``reason`` says why; with a failed ``check``
                the run is judged 'unresolved'),
* ``max_step``  cap the next step (an event it watches is near).

:class:`StepGuard` is the tracker every time-accurate run carries.
"""

from typing import Any, Protocol, Sequence, runtime_checkable

import numpy as np

from .checks import POSITIVITY, Check, extremes

#: one step may change A by at most this fraction (int |A - A_old| / int A) after the
#: first INITIAL_STEPS steps and INITIAL_TIME (half the strain relaxation time: a
#: discontinuous initial state, e.g. demo_merge's copies, relaxes within it at any dT,
#: which backward Euler damps); a run of fewer than MIN_STEPS steps is not resolved in time
STEP_CHANGE = 0.05
INITIAL_STEPS = 2
INITIAL_TIME = 0.5
MIN_STEPS = 4


@runtime_checkable
class Observer(Protocol):
    """What a strategy's loop calls after every step, ``observer(model, state)`` (a tracker, a
    frame writer, the progress line), and ``start(model, state)`` once where it has one."""

    def __call__(self, model: Any, state: Any) -> None: ...


@runtime_checkable
class Stopping(Protocol):
    """An observer that may end a run (a tracker): ``stop``, ``reason``, ``check`` (a failed
    Check makes the run 'stopped') and ``max_step`` (a cap on the next step, or None)."""

    stop: bool
    reason: str
    check: Any
    max_step: float | None

    def __call__(self, model: Any, state: Any) -> None: ...


class Tracker:
    """A base for trackers (it satisfies :class:`Stopping`): ``start(model, state)`` once, then
    ``tracker(model, state)`` after every step; ``stop``, ``reason``, ``check``
    and ``max_step`` as in the module docstring."""

    stop, reason, check, max_step = False, "", None, None

    def start(self, model, state) -> None:
        pass

    def __call__(self, model, state):
        pass


def stopper(observers: Sequence[Observer]) -> Observer | None:
    """The first observer that has set ``stop``, or None."""
    return next((o for o in observers if getattr(o, "stop", False)), None)


def step_cap(observers: Sequence[Observer]) -> float:
    """The smallest ``max_step`` any observer sets (inf if none)."""
    return min([np.inf] + [float(o.max_step) for o in observers if isinstance(o, Stopping) and o.max_step])


def stop_here(result, observers: Sequence[Observer], t: float) -> bool:
    """After a step: if a tracker has stopped the run, say so in ``result``
    (its failed check, if any, makes the run 'stopped': judged 'unresolved')
    and return True."""
    tracker = stopper(observers)
    if tracker is None:
        return False
    check = getattr(tracker, "check", None)
    if check is not None and not check.ok:
        result.status = "stopped"
        result.checks[check.name] = check.as_dict()
    else:
        result.add_message(getattr(tracker, "reason", "") or f"stopped at T = {t:.6g} by {type(tracker).__name__}")
    return True


class StepGuard(Tracker):
    """After every step (V, A, e are finite: TimeStep.advance has checked),
    A >= -POSITIVITY max A (or no more negative, relative to max A, than the
    initial state was: a copied coarse state may undershoot), and, with
    ``change``, the step's change int |A - A_old| at most STEP_CHANGE of int A
    (after INITIAL_STEPS). The first violation stops the run."""

    def __init__(self, change=True):
        self.change = change  # not under error control (BDF2): the controller bounds the change
        self.first_step, self.t0, self.bound = 0, 0.0, POSITIVITY

    def start(self, model, state) -> None:
        self.first_step, self.t0 = state.step, state.t
        lo, hi = extremes(model)
        self.bound = max(POSITIVITY, -lo / hi if hi > 0 else 0.0)

    def __call__(self, model, state):
        if state.final or self.stop:
            return
        where = f"at T = {state.t:.6g} (step {state.step})"
        lo, hi = extremes(model)
        f = model.functionals
        # the step's change against int |A| (a front crossing a node in one step at Courant
        # number 1 changes that node by the whole front: a max norm would reject accurate runs)
        change = state.rates[0] * state.dt * f.volume / max(abs(f.integrate("mass")), 1e-300)
        ratio = -lo / hi if hi > 0 else np.inf
        if ratio > self.bound * (1 + 1e-9):
            self._fail(Check("positivity", ratio, self.bound, False,
                             f"min A = {lo:.3g} against max A = {hi:.3g} {where}: use a smaller --dt "
                             f"(now {state.dt:.3g}) or more --cells"))
        elif self.change and change > STEP_CHANGE and state.step - self.first_step > INITIAL_STEPS and \
                state.t - self.t0 > INITIAL_TIME:
            self._fail(Check("time_step", change, STEP_CHANGE, False,
                             f"one step changed A by {change:.2g} of int A {where}: the transient is not "
                             f"resolved in time; use --dt <= {state.dt / 4:.3g}"))

    def _fail(self, check):
        self.stop, self.check, self.reason = True, check, f"{check.name}: {check.fix}"
