"""The states a study has solved on one Model, handed out nearest first as the starts of its
next solve: continuation from the nearest already-solved states (the sweep's paths, the
boundaries' solver, the fit's droplets)."""

from typing import Any

from ..parameters import Parameters, distance


class Solved:
    """(Parameters, state) pairs of one Model's solved states, the newest first, at most
    ``keep`` of them (None: all)."""

    def __init__(self, keep: int | None = None):
        self.states: list = []
        self.keep = keep

    def __len__(self) -> int:
        return len(self.states)

    def add(self, params: Parameters, state) -> None:
        """A new solved state (the Model's snapshot)."""
        self.states.insert(0, (params, state))
        if self.keep is not None:
            del self.states[self.keep:]

    def newest(self) -> Any:
        """The last state added, or None."""
        return self.states[0] if self.states else None

    def nearest(self, params: Parameters, n: int, besides=None) -> list:
        """The n states nearest to ``params`` (ties: the newer first), ``besides`` left out."""
        return sorted((s for s in self.states if s is not besides), key=lambda s: distance(s[0], params))[:n]
