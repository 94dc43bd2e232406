"""An elliptic droplet x^2/a^2 + y^2/b^2 < 1 (gmsh mesh), the boundary velocity
-V0 n: polymerisation normal to the boundary. (The geometry added as one class
in one file: everything else comes from the base class.)"""

from typing import Any

import numpy as np

from .base import Geometry
from .gmsh import gmsh_mesh


class Ellipse(Geometry):
    """Semi-axes a (along x) and b; ``cells`` across the unit length."""

    def __init__(self, name, description, a=1.0, b=0.6):
        self.name, self.description, self.a, self.b = name, description, float(a), float(b)

    def identity(self) -> tuple[Any, ...]:
        return (*super().identity(), self.a, self.b)

    def create_mesh(self, comm, cells) -> Any:
        return gmsh_mesh(comm, 2, 1.0 / cells, lambda occ: occ.addDisk(0, 0, 0, self.a, self.b))

    def radius(self) -> float:
        return self.a

    def inward(self, x) -> np.ndarray:
        """-n: minus the normalised gradient of x^2/a^2 + y^2/b^2."""
        g = np.array([x[0] / self.a ** 2, x[1] / self.b ** 2])
        norm = np.linalg.norm(g, axis=0)
        return -g / np.where(norm > 0, norm, 1.0)

    def mean_influx(self, V0) -> float:
        """V0 times perimeter / area; the perimeter 4 a E(1 - b^2/a^2) (a >= b)."""
        from scipy.special import ellipe

        a, b = max(self.a, self.b), min(self.a, self.b)
        return V0 * 4 * a * ellipe(1 - (b / a) ** 2) / (np.pi * a * b)


ELLIPSE = Ellipse("ellipse", "the ellipse x^2 + (y/0.6)^2 < 1 (gmsh mesh), boundary velocity -V0 n")
