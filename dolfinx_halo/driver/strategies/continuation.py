"""The 'continuation' strategy: a steady state at ``target`` parameters by
natural parameter continuation from converged states at other parameters (a
sweep's neighbours): Newton from the first start along a path of parameter
steps, the path halved up to ``halvings`` times on failure; then from each
other start with one halving; last of all Newton (PTC) from the uniform state.
"""

from dataclasses import dataclass, field, replace



from ...parameters import CONTINUED, Parameters
from ..result import Result
from .base import Strategy
from .newton import Newton


@dataclass
class Continuation(Strategy):
    """``starts``: [(Parameters, state snapshot)], nearest first."""

    name = "continuation"  # its answers are Newton's (Result.strategy says "newton")
    seeks_steady = True
    time_series = False
    target: object = None
    starts: list = field(default_factory=list)
    tol: float = 1e-10
    stability: bool = True
    pseudo_time_steps: int = 0
    halvings: int = 3

    @classmethod
    def from_options(cls, options, model, start="uniform", dt=None, starts=()) -> "Continuation":
        """A sweep's point: from ``starts`` (nearest first), else PTC from the uniform
        state; no time loop as the last resort (over demo_phase's alpha = 1 panel, 2000
        such steps found nothing continuation and PTC had missed, and cost 28 s)."""
        return cls(target=options.params, starts=list(starts), tol=options.newton_tol, stability=options.stability)

    def run(self, model, observers=(), t0=0.0, step0=0, check=True) -> Result:
        """Each Newton solve is judged on its own (the last of a path with every
        check); the first path that ends in a found state is the answer."""
        for n, (previous, state) in enumerate(self.starts):
            for level in range(self.halvings + 1 if n == 0 else 2):
                model.restore(state)
                path = parameter_path(previous, self.target, 2 ** level)
                for k, p in enumerate(path):
                    model.update_parameters(p)
                    last = k == len(path) - 1
                    step = Newton(tol=self.tol, initial="current", fallback=False, stability=self.stability and last)
                    result = step.run(model, observers, t0, step0, check=check and last)
                    if not result.found:
                        break
                if result.found:
                    how = f"continuation from {label(previous)} in {len(path)} step(s)"
                    result.message = how + (f"; {result.message}" if result.status == "unresolved" else "")
                    return result
        model.update_parameters(self.target)
        return Newton(tol=self.tol, initial="uniform", stability=self.stability,
                      pseudo_time_steps=self.pseudo_time_steps).run(model, observers, t0, step0, check=check)


def parameter_path(start, end, n) -> list[Parameters]:
    """n parameter steps from start to end: geometric in a parameter that is
    positive at both ends, linear otherwise; the last is ``end`` itself."""
    path = []
    for k in range(1, n):
        s = k / n
        values = {}
        for name in CONTINUED:
            a, b = getattr(start, name), getattr(end, name)
            values[name] = a * (b / a) ** s if a > 0 and b > 0 else a + (b - a) * s
        path.append(replace(end, **values))
    return path + [end]


def label(p) -> str:
    return f"Gamma = {p.Gamma:.4g}, V0 = {p.V0:.4g}, alpha = {p.alpha:.4g}"
