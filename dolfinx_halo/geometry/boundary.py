"""Where actin assembles and which way its boundary velocity points: the assembling
boundary and its facets, the inward direction, mirror lines of a reduced domain and
points where V is pinned (the boundary data of :mod:`dolfinx_halo.model.boundary`)."""

from typing import Callable

import numpy as np
from dolfinx import mesh as dmesh


class Boundary:
    """The boundary data of a droplet: the whole boundary assembles, V0 points to the
    centre, no mirror line and no pinned point (the base behaviour)."""

    def assembling_boundary(self, x) -> np.ndarray:
        """Marker of the boundary where actin assembles (V = V0 inward, A = 1,
        e = e_b): the whole boundary."""
        return np.full(x.shape[1], True)

    def assembling_facets(self, mesh) -> np.ndarray:
        """The (local) boundary facets where actin assembles: those whose vertices the
        marker finds, less those on a mirror line (a facet of a refined curved boundary
        need not lie on the curve, so a sector's arc is what its mirror lines leave)."""
        fdim = mesh.topology.dim - 1
        facets = dmesh.locate_entities_boundary(mesh, fdim, self.assembling_boundary)
        for _, marker in self.symmetry_conditions():
            facets = np.setdiff1d(facets, dmesh.locate_entities_boundary(mesh, fdim, marker))
        return facets.astype(np.int32)

    def inward(self, x) -> np.ndarray:
        """Unit direction of the boundary velocity at points x (shape (3, n)):
        towards the centre (the supplement's Eq. 33 read as 'radially inward';
        -n on a sphere)."""
        d = self.centre_point[: self.mesh_dim, None] - x[: self.mesh_dim]  # type: ignore[attr-defined]  # (a mixin of Geometry)
        norm = np.linalg.norm(d, axis=0)
        return d / np.where(norm > 0, norm, 1.0)

    def symmetry_conditions(self) -> tuple[tuple[int, Callable[[np.ndarray], np.ndarray]], ...]:
        """((component i, marker), ...): V_i = 0 on the boundary the marker finds
        (a mirror line of a reduced domain); none by default."""
        return ()

    def pinned_velocity(self) -> Callable[[np.ndarray], np.ndarray] | None:
        """Marker of the points where V = 0 besides the boundary data, or None."""
        return None
