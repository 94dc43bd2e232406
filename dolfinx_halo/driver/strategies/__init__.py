"""How to step, chosen by name. A new strategy is one file and a line here."""

from .base import Options, Strategy
from .bdf2 import BDF2
from .continuation import Continuation
from .newton import Newton
from .pseudo_time import PseudoTime
from .transient import Transient

#: the strategies a run can be asked for by name (continuation is a sweep's, given its starts)
_BY_NAME: tuple[type[Strategy], ...] = (Transient, BDF2, PseudoTime, Newton)
STRATEGIES: dict[str, type[Strategy]] = {s.name: s for s in _BY_NAME}
#: the steady ones, for --solver
STEADY_SOLVERS = tuple(name for name, s in STRATEGIES.items() if s.seeks_steady)

__all__ = ["BDF2", "Continuation", "Newton", "Options", "PseudoTime", "STEADY_SOLVERS", "STRATEGIES", "Strategy", "Transient"]
