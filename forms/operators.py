"""Differential operators and volume element for the three kinds of geometry.

Every form in this package is written once, in terms of an ``ops`` object:

* ``ops.vec(V)``      the velocity as a UFL vector,
* ``ops.grad(f)``     gradient of a scalar,
* ``ops.grad_vec(V)`` velocity gradient tensor,
* ``ops.div(V)``      divergence of the velocity,
* ``ops.J``           volume element, so that ``f * ops.J * ops.dx`` is the
                      integral of f over the physical domain,
* ``ops.n``           outward unit normal on the boundary,
* ``ops.inflow``      1 on the assembling boundary, 0 on the rest (a radial
                      mesh's inner end),
* ``ops.inner``       None, or the radius r_min of the inner end of a radial
                      mesh that leaves out the centre: there the flow leaves
                      the domain into the centre (no condition on A and e) and
                      the force balance takes the traction of the local
                      stagnation flow V ~ -kappa r (:func:`.force_balance.force_balance`).

:class:`Cartesian` is the plain 2D/3D case. :class:`Radial` is the same
calculus for fields that depend on the distance R from the centre only, on an
interval mesh [0, 1]: the velocity is V(R) e_R, and in d dimensions

    grad f = (f')                    div V  = R^(1-d) (R^(d-1) V)'
    grad V = diag(V', V/R, ..., V/R)    dV = omega_d R^(d-1) dR

with omega_d the area of the unit sphere S^(d-1) (2, 2 pi, 4 pi), so
integrals are over the whole strip [-1, 1], disk or ball.

:class:`Axisymmetric` is the 3D calculus for fields symmetric about an axis,
without swirl, on the meridian half-plane (z, rho) = (x[0], x[1]), rho >= 0 the
distance from the axis (the x axis of the mesh): V = (V_z, V_rho) and

    grad V = [[dV_z/dz, dV_z/drho, 0], [dV_rho/dz, dV_rho/drho, 0], [0, 0, V_rho/rho]]
    div V  = dV_z/dz + dV_rho/drho + V_rho/rho,      dV = 2 pi rho dz drho,

so that integrals are over the solid of revolution (V_rho = 0 on the axis).
"""

import math
from typing import Any

import ufl

#: area of the unit sphere S^(d-1): the strip [-1, 1] has two end points.
SPHERE_AREA = {1: 2.0, 2: 2.0 * math.pi, 3: 4.0 * math.pi}


class Cartesian:
    """Operators on a 2D or 3D mesh: plain UFL calculus, unit volume element."""

    radial_dim = None

    def __init__(self, mesh, quadrature_degree=None):
        md = {} if quadrature_degree is None else {"quadrature_degree": quadrature_degree}
        self.dim = mesh.geometry.dim
        self.x = ufl.SpatialCoordinate(mesh)
        self.dx = ufl.dx(domain=mesh, metadata=md)
        self.ds = ufl.ds(domain=mesh, metadata=md)
        self.n = ufl.FacetNormal(mesh)
        self.h = ufl.CellDiameter(mesh)
        self.J = 1.0
        self.inflow = 1.0
        self.inner = None

    def vec(self, V) -> Any:
        return V

    def grad(self, f) -> Any:
        return ufl.grad(f)

    def grad_vec(self, V) -> Any:
        return ufl.grad(V)

    def div(self, V) -> Any:
        return ufl.div(V)


class Radial(Cartesian):
    """Operators for radially symmetric fields of a d-dimensional ball (d = 1, 2, 3)
    on the interval mesh [0, 1]; the velocity is a scalar, its radial component."""

    def __init__(self, mesh, d, quadrature_degree=None, inner=None):
        if d not in SPHERE_AREA:
            raise ValueError(f"radial dimension must be 1, 2 or 3, not {d}")
        super().__init__(mesh, quadrature_degree)
        self.radial_dim = d
        self.dim = d
        self.r = self.x[0]
        self.J = SPHERE_AREA[d] * (self.r ** (d - 1) if d > 1 else 1.0)
        self.inflow = (1.0 + self.n[0]) / 2.0  # the end R = 1 (n = +1), not the inner end (n = -1)
        self.inner = inner

    def vec(self, V) -> Any:
        return ufl.as_vector([V])

    def grad(self, f) -> Any:
        return ufl.as_vector([f.dx(0)])

    def grad_vec(self, V) -> Any:
        d = self.radial_dim
        return ufl.diag(ufl.as_vector([V.dx(0)] + [V / self.r] * (d - 1)))

    def div(self, V) -> Any:
        d = self.radial_dim
        return V.dx(0) + (d - 1) * V / self.r if d > 1 else V.dx(0)


class Axisymmetric(Cartesian):
    """Operators for 3D fields symmetric about the mesh's x axis (no swirl) on the
    meridian half-plane x[1] >= 0: V = (V_z, V_rho), the volume element 2 pi rho."""

    def __init__(self, mesh, quadrature_degree=None):
        super().__init__(mesh, quadrature_degree)
        self.dim = 3
        self.rho = self.x[1]
        self.J = 2.0 * math.pi * self.rho

    def grad_vec(self, V) -> Any:
        g = ufl.grad(V)
        return ufl.as_matrix([[g[0, 0], g[0, 1], 0.0], [g[1, 0], g[1, 1], 0.0], [0.0, 0.0, V[1] / self.rho]])

    def div(self, V) -> Any:
        return ufl.div(V) + V[1] / self.rho
