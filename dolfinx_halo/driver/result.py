"""What a strategy reports (:class:`Result`) and what observers are told after
every step (:class:`RunState`)."""

from dataclasses import dataclass, field
from typing import Any, Sequence

from .trackers import Observer

#: every status a run can end with ('stopped' is internal: a tracker ended the run on a
#: failed check, and dolfinx_halo.driver.checks.apply_checks makes it 'unresolved')
STATUSES = ("steady", "completed", "unresolved", "not_steady", "diverged")
#: the statuses of a run without an answer (exit status 3)
NO_ANSWER = ("not_steady", "diverged", "unresolved")


@dataclass
class RunState:
    """What an observer is told: time, step count, the step size in use, and
    the latest rates (time steps) or residual (Newton)."""

    t: float
    step: int
    dt: float
    rates: tuple | None = None
    residual: float | None = None
    final: bool = False


@dataclass
class Result:
    """The outcome of one run.

    status      'steady' (certified, every check passed), 'completed' (a
                transient run reached T, every check passed), 'unresolved'
                (found, but a check failed: see ``checks`` and the message),
                'not_steady' (gave up), 'diverged' (a solve failed or blew up)
    found       the strategy found its answer (steady or completed) before
                the checks judged it (continuation may start from it)
    checks      {name: {value, limit, ok[, fix]}} (dolfinx_halo.driver.checks)
    residual    the strategy's own convergence measure: the relative residual
                of the steady equations (newton), the largest mean rate
                (time steps)
    steps       time steps taken (newton: PTC steps and Newton iterations)
    dt          the step size in use at the end (a resumed run goes on with it)

    A run of a Case (:func:`dolfinx_halo.run`) also carries ``summary`` (the
    dict of summary.json), ``profile`` (the columns of profile.csv, numpy
    arrays, on rank 0), the ``model`` holding the final state, and the ``case``.
    """

    strategy: str
    status: str = "not_steady"
    t_end: float = 0.0
    steps: int = 0
    iterations: int = 0
    dt: float = 0.0
    residual: float = float("inf")
    residual_abs: float | None = None  # newton: |F| itself
    newton_iterations: int | None = None
    tolerance: float | None = None  # a steady search: the tolerance it met (or missed)
    rates: tuple = (float("inf"), float("inf"))
    check_rates: tuple | None = None
    wall_s: float = 0.0
    message: str = ""
    stability: dict | None = None
    history: list = field(default_factory=list)
    diagnosis: dict | None = None  # a run without an answer: why (dolfinx_halo.driver.probe)
    found: bool = False
    checks: dict = field(default_factory=dict)
    residual_limit: float | None = None  # newton at its rounding floor: the floor it attained
    summary: Any = None  # these three: set by a run of a Case (dolfinx_halo.run), None on a strategy's
    profile: Any = None
    model: Any = None
    case: object = None
    found_first: bool = False  # run(): the search found its state on the given model (before refinement)
    start_fate: dict | None = None  # the march whose settled profile Newton went on from (driver/start.py)

    @property
    def steady(self) -> bool:
        return self.status == "steady"

    @property
    def failed_checks(self) -> list[str]:
        return [name for name, c in self.checks.items() if not c["ok"]]

    def add_message(self, words) -> None:
        self.message = f"{self.message}; {words}" if self.message else words

    def facts(self) -> dict[str, Any]:
        """The run facts of summary.json."""
        return {"solver": self.strategy, "status": self.status, "steady": self.steady, "steps": self.steps,
                "newton_iterations": self.newton_iterations, "t_end": self.t_end, "dt_final": self.dt,
                "residual": self.residual, "residual_abs": self.residual_abs,
                "rate_A": self.rates[0], "rate_e": self.rates[1],
                "check_rates": list(self.check_rates) if self.check_rates else None,
                "solve_wall_s": self.wall_s, "message": self.message, "stability": self.stability,
                "found": self.found, "checks": self.checks, "failed_checks": self.failed_checks}

    @classmethod
    def from_facts(cls, summary, **more) -> "Result":
        """The Result whose :meth:`facts` a summary.json holds (non-finite numbers were
        written as null); ``more``: profile, case, ... ."""
        def number(key, default) -> Any:
            return default if summary.get(key) is None else summary[key]

        rates = (number("rate_A", float("inf")), number("rate_e", float("inf")))
        return cls(strategy=summary.get("solver", ""), status=summary.get("status", "not_steady"),
                   t_end=number("t_end", 0.0), steps=number("steps", 0), dt=number("dt_final", 0.0),
                   residual=number("residual", float("inf")), residual_abs=summary.get("residual_abs"),
                   newton_iterations=summary.get("newton_iterations"), rates=rates,
                   check_rates=tuple(summary["check_rates"]) if summary.get("check_rates") else None,
                   wall_s=number("solve_wall_s", 0.0), message=summary.get("message", ""),
                   stability=summary.get("stability"), diagnosis=summary.get("diagnosis"),
                   found=bool(summary.get("found")), checks=summary.get("checks") or {}, summary=summary, **more)


def notify(observers: Sequence[Observer], model, state, start: bool = False) -> None:
    """Call every observer with ``state`` (its ``start`` method when ``start``)."""
    for obs in observers:
        if start:
            if hasattr(obs, "start"):
                obs.start(model, state)
        else:
            obs(model, state)


def stability_facts(report) -> tuple[bool | None, float | None, bool | None]:
    """(stable, max_real, oscillatory) of a stability report, each None where
    none was computed (no report, or a failed eigenvalue solve)."""
    if not (report or {}).get("computed"):
        return None, None, None
    return report["stable"], report["max_real"], report["oscillatory"]
