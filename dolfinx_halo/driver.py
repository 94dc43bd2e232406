"""One road to every answer: ``run(model, strategy, ...)`` -> :class:`Result`.

How to step is a strategy chosen by name; when to stop belongs to it:

* ``transient``    time-accurate backward-Euler steps of dT up to T, V lagged
                   (:func:`dolfinx_halo.timestepping.march`);
* ``bdf2``         time-accurate, second-order, error-controlled steps of the
                   coupled system up to T (:func:`dolfinx_halo.bdf.bdf2`);
* ``pseudo-time``  the same steps at a large dT until the mean rates are below
                   tol, confirmed by a short check step
                   (:func:`dolfinx_halo.timestepping.pseudo_time`);
* ``newton``       Newton's method on the coupled steady equations, globalised
                   by pseudo-transient continuation from the uniform state
                   (:func:`dolfinx_halo.steady.newton`), with the linear
                   stability of the answer.

Every answer is judged before it is returned (:func:`judge`, the checks of
:mod:`dolfinx_halo.checks`): a 'steady' or 'completed' state that fails a
check is 'unresolved' (or 'diverged'), the message naming the check and its fix.

Observers (field series, checkpoints, monitors) are called as
``obs(model, state)`` with a :class:`RunState` after every step (``state.final``
once at the end), and ``obs.start(model, state)`` before the first, if they
have it: they keep their own schedules, the loops know nothing about files.
"""

import time
from dataclasses import dataclass, field

@dataclass
class RunState:
    """What an observer is told: time, step count, the step size in use, and
    the latest rates (pseudo-time) or residual (Newton)."""

    t: float
    step: int
    dt: float
    rates: tuple | None = None
    residual: float | None = None
    final: bool = False


@dataclass
class Result:
    """The outcome of one run of one strategy.

    status      'steady' (certified, every check passed), 'completed' (a
                transient run reached T, every check passed), 'unresolved'
                (found, but a check failed: see ``checks`` and the message),
                'not_steady' (gave up), 'diverged' (a solve failed or blew up)
    found       the strategy found its answer (steady or completed) before
                the checks judged it (continuation may start from it)
    checks      {name: {value, limit, ok[, fix]}} (see dolfinx_halo.checks)
    residual    the strategy's own convergence measure: the relative residual
                of the steady equations (newton), the largest mean rate
                (pseudo-time, transient)
    steps       time steps taken (for newton: PTC steps and Newton iterations)
    dt          the step size in use at the end (a resumed run goes on with it)
    """

    strategy: str
    status: str = "not_steady"
    t_end: float = 0.0
    steps: int = 0
    iterations: int = 0
    dt: float = 0.0
    residual: float = float("inf")
    residual_abs: float = float("inf")
    rates: tuple = (float("inf"), float("inf"))
    check_rates: tuple | None = None
    wall_s: float = 0.0
    message: str = ""
    stability: dict | None = None
    history: list = field(default_factory=list)
    found: bool = False
    checks: dict = field(default_factory=dict)
    residual_limit: float | None = None  # newton at its rounding floor: the floor it attained

    @property
    def steady(self):
        return self.status == "steady"

    @property
    def failed_checks(self):
        return [name for name, c in self.checks.items() if not c["ok"]]

    def facts(self):
        """The run facts of summary.json."""
        return {"solver": self.strategy, "status": self.status, "steady": self.steady, "steps": self.steps,
                "newton_iterations": self.iterations if self.strategy == "newton" else None,
                "t_end": self.t_end, "dt_final": self.dt, "residual": self.residual,
                "residual_abs": self.residual_abs if self.strategy == "newton" else None,
                "rate_A": self.rates[0], "rate_e": self.rates[1],
                "check_rates": list(self.check_rates) if self.check_rates else None,
                "solve_wall_s": self.wall_s, "message": self.message, "stability": self.stability,
                "found": self.found, "checks": self.checks, "failed_checks": self.failed_checks}


def strategies():
    """{name: function(model, **options) -> Result}."""
    from .bdf import bdf2
    from .steady import newton
    from .timestepping import march, pseudo_time

    return {"transient": march, "bdf2": bdf2, "pseudo-time": pseudo_time, "newton": newton}


def run(model, strategy, check=True, **options):
    """Run ``model`` with the named strategy (see the strategy for its
    options) and, with ``check``, judge the answer (:func:`judge`); a Newton
    steady state that stands gets its linear stability (option
    ``stability``, default True)."""
    try:
        solve = strategies()[strategy]
    except KeyError:
        raise ValueError(f"unknown strategy {strategy!r}; choose from {', '.join(strategies())}") from None
    try:
        result = solve(model, **options)
    finally:  # however the run ended, a signal now stops at once (dolfinx_halo.signals)
        from . import signals

        signals.disarm()
    result.found = result.status in ("steady", "completed")
    if check:
        judge(model, result, options.get("tol") if strategy == "newton" else None)
    if strategy == "newton" and options.get("stability", True) and result.steady:
        from .steady import linear_stability

        t = time.perf_counter()
        result.stability = linear_stability(model)
        result.stability["wall_s"] = time.perf_counter() - t
    return result


def judge(model, result, newton_tol=None):
    """Attach the checks of the model's state to ``result``; a found answer
    that fails one becomes 'unresolved' ('diverged' if not finite), with the
    failed checks and their fixes in the message."""
    from .checks import PSEUDO_TIME_RESIDUAL, Check, assess

    if result.status == "diverged":
        return result
    steady = result.status == "steady"
    measured = result.residual if result.strategy == "newton" and steady else None
    limit = newton_tol if newton_tol is not None else PSEUDO_TIME_RESIDUAL
    checks = assess(model, steady and result.found, measured, max(limit, result.residual_limit or 0.0))
    result.checks = {**{c.name: c.as_dict() for c in checks}, **result.checks}  # the strategy's own come last
    own = [Check(name, c["value"], c["limit"], c["ok"], c.get("fix", "")) for name, c in result.checks.items()
           if name not in {c.name for c in checks} and not c["ok"]]  # the strategy's own (e.g. time_error)
    failed = [c for c in checks if not c.ok] + (own if result.found else [])
    if failed and result.found:
        result.status = "diverged" if failed[0].name == "finite" else "unresolved"
        words = "; ".join(f"{c.name} ({c.fix})" if c.fix else c.name for c in failed)
        result.message = (result.message + "; " if result.message else "") + f"failed checks: {words}"
    return result


def notify(observers, model, state, start=False):
    """Call every observer with ``state`` (its ``start`` method when ``start``)."""
    for obs in observers:
        if start:
            if hasattr(obs, "start"):
                obs.start(model, state)
        else:
            obs(model, state)
