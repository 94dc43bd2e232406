"""Geometries of the droplet and the meshes that discretise them.

A :class:`Geometry` says how to mesh the domain, which boundary assembles
actin, and which way the boundary velocity points. Radial geometries are the
interval [0, 1] in the distance R from the centre, solved with the radial
operators of :mod:`dolfinx_halo.forms.operators`.
"""

from dataclasses import dataclass

import numpy as np
from dolfinx import mesh as dmesh


@dataclass(frozen=True)
class Geometry:
    name: str
    dim: int  # dimension of the physical droplet
    radial: bool  # True: radially symmetric reduction on [0, 1]
    description: str

    def create_mesh(self, comm, cells):
        """Mesh with ``cells`` cells across the unit radius."""
        if self.radial:
            return dmesh.create_interval(comm, int(cells), [0.0, 1.0])
        raise NotImplementedError(f"geometry {self.name!r} has no mesh generator yet")

    def assembling_boundary(self, x):
        """Marker of the boundary where actin assembles (V = V0 inward, A = 1, e = e_b)."""
        return np.isclose(x[0], 1.0)

    def centre(self, x):
        """Marker of the symmetry centre R = 0 (radial geometries), where V = 0."""
        return np.isclose(x[0], 0.0)

    def inward(self, x):
        """Direction of the boundary velocity at points x (shape (3, n)): for the
        radial reduction the radial component -1."""
        return -np.ones(x.shape[1])


GEOMETRIES = {
    g.name: g
    for g in (
        Geometry("strip", 1, True, "the strip -1 < x < 1, symmetric about x = 0 (d = 1)"),
        Geometry("cylinder", 2, True, "the radially symmetric disk / cylinder (d = 2)"),
        Geometry("sphere", 3, True, "the radially symmetric sphere (d = 3)"),
    )
}


def get_geometry(name):
    try:
        return GEOMETRIES[name]
    except KeyError:
        raise ValueError(f"unknown geometry {name!r}; choose from {', '.join(GEOMETRIES)}") from None
