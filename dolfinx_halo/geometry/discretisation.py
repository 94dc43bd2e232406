"""What the forms are built with on a droplet and how large its systems are: the forms'
operators (grad, div, the volume element), the spaces of V, and the size of the
unknowns (the memory check, the ranks a mesh can be shared by). The base behaviour of
a 2D/3D mesh; the radial reductions use the radial operators and a scalar V."""

from typing import Any

from dolfinx_halo.forms import Cartesian


class Discretisation:
    """The operators and spaces the forms use on a droplet, and its systems' size."""

    #: systems are banded (1D): a direct factorisation is cheap at any size (dolfinx_halo.solvers.direct)
    banded = False

    def operators(self, mesh, degree) -> Any:
        """The forms' operators (grad, div, volume element) on ``mesh``, with a
        quadrature exact for products of degree ``degree`` fields."""
        return Cartesian(mesh, quadrature_degree=2 * degree + 1)

    def velocity_degree(self, degree) -> int:
        """The Lagrange degree of V when a case does not say: degree + 1, so that div V, which
        drives compression in the transport equations, lies in the space of A and e."""
        return degree + 1

    def velocity_shape(self, mesh) -> tuple[int] | None:
        """Value shape of V: a vector of the mesh's dimension."""
        return (mesh.geometry.dim,)

    def estimated_unknowns(self, cells, degree, vdegree) -> float:
        """An upper estimate of the unknowns (V, A, e), for the memory check."""
        span = 2.0 * cells  # cells across a domain of diameter at most 2
        n = self.mesh_dim  # type: ignore[attr-defined]  # (a mixin of Geometry)
        return n * (vdegree * span) ** n + 2 * (degree * span) ** n

    def max_ranks(self, cells) -> int | None:
        """The most MPI ranks a mesh of ``cells`` can be shared by, or None (no limit)."""
        return None
