"""The unit ball for states symmetric about an axis (no swirl), on its meridian:
the half disk rho >= 0 of the (z, rho) plane (z = x[0] along the axis, rho = x[1]
the distance from it), or its quarter z, rho >= 0 for states also mirror-symmetric
about the equator z = 0. The forms take the axisymmetric operators of
:mod:`dolfinx_halo.forms.operators` (volume element 2 pi rho, hoop strain
V_rho / rho); V_rho = 0 on the axis. A 3D state at the cost of a 2D mesh: the
meridian's mesh is the disk sector's (geometry.gmsh), graded the same way."""

from typing import Any

import numpy as np

from dolfinx_halo.forms import Axisymmetric
from .gmsh import BALL, SECTORS, SHELL_DIRECTIONS, Ball


class Meridian(Ball):
    """The unit ball (dim 3) on the half (``sector`` 'half') or quarter ('quarter') of
    its meridian disk."""

    def __init__(self, name, description, sector="half"):
        if sector not in ("half", "quarter"):
            raise ValueError("the meridian is the half disk rho >= 0, or its quarter z >= 0")
        self.name, self.dim, self.description, self.sector = name, 3, description, sector

    @property
    def mesh_dim(self) -> int:
        return 2

    def operators(self, mesh, degree) -> Any:
        """Axisymmetric operators; the quadrature one degree higher for the weight rho."""
        return Axisymmetric(mesh, quadrature_degree=2 * degree + 2)

    def volume_weight(self, x) -> np.ndarray:
        """2 pi rho: the volume of revolution of the meridian's area element."""
        return 2.0 * np.pi * np.asarray(x)[:, 1]

    def estimated_unknowns(self, cells, degree, vdegree) -> float:
        span = 2.0 * cells
        return 2 * SECTORS[self.sector][1] * (2 * (vdegree * span) ** 2 + 2 * (degree * span) ** 2)

    def shell_directions(self) -> tuple[np.ndarray, np.ndarray | None]:
        """The meridian's half circle, each direction weighted by sin of its angle from
        the axis: the mean over the sphere of an axisymmetric field."""
        n = SHELL_DIRECTIONS[2]
        lo, hi = SECTORS[self.sector][2]
        t = lo + (hi - lo) * (np.arange(n) + 0.5) / n
        return np.stack([np.cos(t), np.sin(t), np.zeros(n)], axis=1), np.sin(t)


BALL_AXISYMMETRIC = Meridian("ball_axisymmetric", "the unit ball for axisymmetric states, on its meridian half "
                             "disk (z, rho >= 0; gmsh mesh), boundary velocity -V0 n")
HALF_BALL_AXISYMMETRIC = Meridian("half_ball_axisymmetric", "the half z >= 0 of the unit ball for states symmetric "
                                  "about the z axis and the plane z = 0, on the quarter of its meridian disk "
                                  "(gmsh mesh), boundary velocity -V0 n", "quarter")
BALL_AXISYMMETRIC.merge_family = HALF_BALL_AXISYMMETRIC.merge_family = BALL.merge_family
