"""One road to every answer: ``run(model, strategy, ...)`` -> :class:`Result`.

How to step is a strategy chosen by name; when to stop belongs to it:

* ``transient``    time-accurate backward-Euler steps up to T
                   (:func:`dolfinx_halo.timestepping.march`);
* ``pseudo-time``  the same steps at a large dT until the mean rates are below
                   tol, confirmed by a short check step
                   (:func:`dolfinx_halo.timestepping.pseudo_time`);
* ``newton``       Newton's method on the coupled steady equations, globalised
                   by pseudo-transient continuation from the uniform state
                   (:func:`dolfinx_halo.steady.newton`), with the linear
                   stability of the answer.

Observers (field series, checkpoints, monitors) are called as
``obs(model, state)`` with a :class:`RunState` after every step (``state.final``
once at the end), and ``obs.start(model, state)`` before the first, if they
have it: they keep their own schedules, the loops know nothing about files.
"""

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

    status      'steady' (certified), 'completed' (a transient run reached T),
                'not_steady' (gave up), 'diverged' (a solve failed or blew up)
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

    @property
    def steady(self):
        return self.status == "steady"

    def facts(self):
        """The run facts of summary.json."""
        return {"solver": self.strategy, "status": self.status, "steady": self.steady, "steps": self.steps,
                "newton_iterations": self.iterations if self.strategy == "newton" else None,
                "t_end": self.t_end, "dt_final": self.dt, "residual": self.residual,
                "residual_abs": self.residual_abs if self.strategy == "newton" else None,
                "rate_A": self.rates[0], "rate_e": self.rates[1],
                "check_rates": list(self.check_rates) if self.check_rates else None,
                "solve_wall_s": self.wall_s, "message": self.message, "stability": self.stability}


def strategies():
    """{name: function(model, **options) -> Result}."""
    from .steady import newton
    from .timestepping import march, pseudo_time

    return {"transient": march, "pseudo-time": pseudo_time, "newton": newton}


def run(model, strategy, **options):
    """Run ``model`` with the named strategy; see the strategy for its options."""
    try:
        solve = strategies()[strategy]
    except KeyError:
        raise ValueError(f"unknown strategy {strategy!r}; choose from {', '.join(strategies())}") from None
    return solve(model, **options)


def notify(observers, model, state, start=False):
    """Call every observer with ``state`` (its ``start`` method when ``start``)."""
    for obs in observers:
        if start:
            if hasattr(obs, "start"):
                obs.start(model, state)
        else:
            obs(model, state)
