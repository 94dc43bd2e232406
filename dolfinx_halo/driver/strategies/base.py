"""What a strategy is: how to step toward an answer, with the options it
declares (its dataclass fields) and the checks it owns.

``strategy.run(model, observers, t0, step0)`` solves (:meth:`Strategy.solve`,
each strategy's own), then :func:`~dolfinx_halo.driver.checks.apply_checks` sets the
status from the checks, then :meth:`Strategy.finish` adds what a judged answer
earns (the newton strategy: its linear stability). Observers are called as
``obs(model, state)`` with a RunState after every step (``state.final`` once
at the end) and ``obs.start(model, state)`` first, if they have it; trackers
among them decide when a time-accurate run stops (:mod:`..trackers`).
"""

from dataclasses import dataclass
from typing import ClassVar

from ...io import signals
from ..checks import PSEUDO_TIME_RESIDUAL, apply_checks
from ..result import Result


@dataclass(frozen=True)
class Options:
    """What the strategies take from a Case (``Case.options()`` builds it): the
    one object a strategy is configured from. T: a time run's end; dt, cfl: its
    step (cfl h / V0 when dt is None); rtol: adaptive BDF2's local error; tol,
    T_max, max_steps: a pseudo-time search; newton_tol: Newton's relative
    residual; stability: the eigenvalues of a steady state."""

    params: object = None
    T: float | None = None
    dt: float | None = None
    cfl: float | None = None
    rtol: float | None = None
    tol: float = 1e-6
    newton_tol: float = 1e-10
    T_max: float = 200.0
    max_steps: int | None = None
    stability: bool = True


@dataclass
class Strategy:
    #: the name a Case, the command line and summary.json use
    name: ClassVar[str] = ""
    #: a steady search (its answer is 'steady'), else a time-accurate run to T ('completed')
    seeks_steady: ClassVar[bool] = False
    #: its steps are a time series (frames of the search can be written)
    time_series: ClassVar[bool] = True
    #: it takes a mesh graded toward a singular centre by default (its work does not scale with
    #: the smallest cell, as a Courant-limited step's does)
    resolves_centre: ClassVar[bool] = False

    @classmethod
    def from_options(cls, options, model, start="uniform", dt=None) -> "Strategy":
        """The strategy of a Case's :class:`Options`, on ``model``: ``start`` is the state a
        steady search starts from ('uniform'; 'current', the model's; 'solved',
        the model's, an answer already: certify it), ``dt`` the step in use of a
        run that goes on (resume)."""
        raise NotImplementedError

    def solve(self, model, observers=(), t0=0.0, step0=0) -> Result:
        """Step ``model`` toward the answer; a Result with the strategy's own checks."""
        raise NotImplementedError

    def residual_limit(self, result) -> float:
        """The bound of the 'residual' check of a steady answer."""
        return PSEUDO_TIME_RESIDUAL

    def measured_residual(self, result) -> float | None:
        """The relative steady residual the strategy measured itself, or None."""
        return None

    def finish(self, model, result) -> None:
        """What a judged answer earns (nothing, by default)."""

    def run(self, model, observers=(), t0=0.0, step0=0, check=True) -> Result:
        """Solve, judge (with ``check``: the model's state too; else only the
        strategy's own checks), finish; returns the Result."""
        try:
            result = self.solve(model, observers, t0, step0)
        finally:  # however the run ended, a signal now stops at once
            signals.disarm()
        result.found = result.status in ("steady", "completed")
        apply_checks(model, result, self.residual_limit(result), self.measured_residual(result), assess_state=check)
        self.finish(model, result)
        return result
