"""The material cells of the march (:mod:`.characteristics`): their state and the
changes made between steps (a cell born at the boundary, cells merged, the form of a
dense cell).

Cell j holds uniform values over its volume (volume coordinate w = R^d, so volumes
are fractions of the droplet's). Cell 0 is the innermost (the material present at
T = 0 until it is gone), the last one the boundary cell being filled. Each regular
cell carries (x, a, b): (volume, A, e), or, once A passes INVERT, (mass, 1 / A, e / A),
whose laws are regular through a blow-up. The boundary cell carries (volume, mass, e
content).
"""

from dataclasses import dataclass, field

import numpy as np

from . import laws

#: a cell whose A passes INVERT carries (mass, 1 / A, e / A); one below 1 / INVERT goes back
INVERT = 2.0


@dataclass
class Cells:
    """The cells at time t (see the module docstring); ``born``: when each began to fill at
    the boundary (0 for the initial material); ``growth``: (t, the smallest 1 / A over the
    birth time, the densest cell's own 1 / A) after each step with a dense cell."""

    t: float
    x: np.ndarray
    a: np.ndarray
    b: np.ndarray
    inverted: np.ndarray
    born: np.ndarray
    growth: list = field(default_factory=list)
    #: cell 0 is still the material present at T = 0 (not merged with later cells)
    original: bool = True
    #: the cells made by merging two (their values at an age depend on when they merged)
    merged: np.ndarray = None  # type: ignore[assignment]  # (set in __post_init__)

    def __post_init__(self):
        if self.merged is None:
            self.merged = np.zeros(len(self.x), bool)

    @classmethod
    def uniform(cls, e_b: float) -> "Cells":
        """The uniform start: one cell (the droplet, A = 1, e = e_b) and an empty boundary cell."""
        return cls(0.0, np.array([1.0, 0.0]), np.array([1.0, 0.0]), np.array([e_b, 0.0]),
                   np.zeros(2, bool), np.zeros(2))

    def fields(self, e_b: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(volume, A, e) of every cell (the boundary cell's from its contents; A = 1, e = e_b
        while it is empty): :func:`.laws.fields`."""
        return laws.fields(np.concatenate([self.x, self.a, self.b]), self.inverted, float(e_b))

    @property
    def A(self) -> np.ndarray:
        return self.fields()[1]

    def edges(self) -> np.ndarray:
        """The outer edge of each cell in w (the last is 1 up to rounding)."""
        return np.cumsum(self.fields()[0])

    def centres(self, d: int) -> np.ndarray:
        """R at the middle (in volume) of each cell."""
        W = self.edges()
        return np.maximum(W - 0.5 * self.fields()[0], 0.0) ** (1.0 / d)

    def mass(self) -> np.ndarray:
        """(int A, int e) per droplet volume: what the cells hold."""
        vol, A, e = self.fields()
        return np.array([np.sum(A * vol), np.sum(e * vol)])

    # -- changes between steps ------------------------------------------------------------------
    def keep(self, which) -> None:
        self.x, self.a, self.b = self.x[which], self.a[which], self.b[which]
        self.inverted, self.born, self.merged = self.inverted[which], self.born[which], self.merged[which]

    def set_form(self) -> None:
        """Cells change form across INVERT (the boundary cell keeps its own)."""
        vol, A, e = self.fields()
        n = len(self.x) - 1
        for mask, inv in ((~self.inverted[:n] & (A[:n] > INVERT), True),
                          (self.inverted[:n] & (A[:n] < 1.0 / INVERT), False)):
            if mask.any():
                idx = np.flatnonzero(mask)
                self.x[idx] = A[idx] * vol[idx] if inv else vol[idx]
                self.a[idx] = 1.0 / A[idx] if inv else A[idx]
                self.b[idx] = e[idx] / A[idx] if inv else e[idx]
                self.inverted[idx] = inv

    def close_boundary_cell(self, e_b: float) -> None:
        """The boundary cell becomes a regular one (its mean values), a new empty one begins."""
        vol, A, e = self.fields(e_b)
        self.x[-1], self.a[-1], self.b[-1] = vol[-1], A[-1], e[-1]
        self.x, self.a, self.b = np.append(self.x, 0.0), np.append(self.a, 0.0), np.append(self.b, 0.0)
        self.inverted, self.born = np.append(self.inverted, False), np.append(self.born, self.t)
        self.merged = np.append(self.merged, False)

    def merge(self, j: int) -> None:
        """Cells j and j + 1 become one: volumes and contents add (mass is kept)."""
        vol, A, e = self.fields()
        v = vol[j] + vol[j + 1]
        self.x[j], self.a[j], self.b[j] = v, (A[j] * vol[j] + A[j + 1] * vol[j + 1]) / v, \
            (e[j] * vol[j] + e[j + 1] * vol[j + 1]) / v
        self.inverted[j] = False
        self.born[j] = self.born[j] if vol[j] >= vol[j + 1] else self.born[j + 1]
        self.original = self.original and j > 0
        self.merged[j] = True
        self.keep(np.arange(len(self.x)) != j + 1)
