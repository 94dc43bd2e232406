"""One road to every answer: a strategy (how to step, chosen by name) runs a
Model, trackers among its observers decide when a time-accurate run stops,
the checks judge the answer, and a :class:`Result` says what was found.

    result = run_strategy(model, "newton", tol=1e-10)

See :mod:`.strategies` (transient, bdf2, pseudo-time, newton, continuation),
:mod:`.checks` (the evidence, and the one place a status is set),
:mod:`.trackers` and :mod:`.refinement`.
"""

from .result import Result, RunState, notify
from .strategies import STEADY_SOLVERS, STRATEGIES, Strategy


def run_strategy(model, strategy, observers=(), t0=0.0, step0=0, check=True, **options) -> Result:
    """Run ``model`` with ``strategy`` (a Strategy, or a name of STRATEGIES
    with its ``options``; an option it does not declare is a TypeError)."""
    if isinstance(strategy, str):
        try:
            strategy = STRATEGIES[strategy](**options)
        except KeyError:
            raise ValueError(f"unknown strategy {strategy!r}; choose from {', '.join(STRATEGIES)}") from None
    elif options:
        raise TypeError("options go to a strategy given by name")
    return strategy.run(model, observers, t0, step0, check=check)


__all__ = ["Result", "RunState", "STEADY_SOLVERS", "STRATEGIES", "Strategy", "notify", "run_strategy"]
