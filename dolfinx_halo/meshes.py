"""Geometries of the droplet and the meshes that discretise them (radial intervals,
boxes from dolfinx, disks and balls from gmsh).

A :class:`Geometry` says how to mesh the domain, which operators and measure
the forms use there, which boundary assembles actin, where V is pinned, which
way the boundary velocity points and how a profile along a radius is sampled,
so that nothing else needs to ask whether a run is radial. Radial geometries
are the interval [0, 1] in the distance R from the centre, solved with the
radial operators of :mod:`dolfinx_halo.forms.operators`.
"""

from dataclasses import dataclass

import numpy as np
from dolfinx import mesh as dmesh


@dataclass(frozen=True)
class Geometry:
    """A droplet shape. ``extent`` is (Lx, Ly) for the box geometries."""

    name: str
    dim: int  # dimension of the physical droplet
    radial: bool  # True: radially symmetric reduction on [0, 1]
    description: str
    shape: str = "interval"  # interval | box | ball
    extent: tuple = (1.0, 1.0)

    @property
    def centre_point(self):
        """The centre of the droplet (3 coordinates)."""
        if self.shape == "box":
            return np.array([self.extent[0] / 2, self.extent[1] / 2, 0.0])
        return np.zeros(3)

    def create_mesh(self, comm, cells):
        """Mesh with ``cells`` cells across the unit length (the radius for
        radial and ball geometries, the edge of the unit square for boxes)."""
        from .compat import settle_coordinate_element

        if self.shape == "interval":
            mesh = dmesh.create_interval(comm, int(cells), [0.0, 1.0])
        elif self.shape == "box":
            n = [max(1, round(cells * L)) for L in self.extent]
            mesh = dmesh.create_rectangle(comm, [[0.0, 0.0], list(self.extent)], n,
                                          dmesh.CellType.triangle, diagonal=dmesh.DiagonalType.crossed)
        else:
            mesh = ball_mesh(comm, self.dim, 1.0 / cells)
        return settle_coordinate_element(mesh)

    def operators(self, mesh, degree):
        """The forms' operators (grad, div, volume element) on ``mesh``, with a
        quadrature exact for products of degree ``degree`` fields (plus the
        radial weight R^(d-1))."""
        from .forms import Cartesian, Radial

        if self.radial:
            return Radial(mesh, self.dim, quadrature_degree=2 * degree + self.dim)
        return Cartesian(mesh, quadrature_degree=2 * degree + 1)

    def velocity_shape(self, mesh):
        """Value shape of V: a scalar (its radial component) in radial symmetry,
        else a vector of the mesh's dimension."""
        return None if self.radial else (mesh.geometry.dim,)

    def pinned_velocity(self):
        """Marker of the points where V = 0 besides the boundary data (the
        symmetry centre R = 0 of a radial geometry), or None."""
        return self.centre if self.radial else None

    @property
    def draws_frames(self):
        """Whether scenes draw PNG frames of A (2D meshes)."""
        return self.dim == 2 and not self.radial

    def profile(self, functions, samples=201):
        """{'r': ..., name: ...} along a radius, sorted by r (rank 0; None
        elsewhere; collective): at the dofs of the first function's space in
        radial symmetry (all must share it), else at ``samples`` points on the
        ray from the centre along +x, taking the x component of vectors (the
        radial one on that ray)."""
        from .evaluation import evaluate, radial_profile

        if self.radial:
            return radial_profile(functions)
        r = np.linspace(0.0, self.radius(), samples)
        points = self.centre_point[None, :] + r[:, None] * np.array([1.0, 0.0, 0.0])
        points[-1, 0] -= 1e-12  # on the boundary, not just outside it
        values = evaluate(functions, points)
        comm = next(iter(functions.values())).function_space.mesh.comm
        return {"r": r, **{name: v[:, 0] for name, v in values.items()}} if comm.rank == 0 else None

    def assembling_boundary(self, x):
        """Marker of the boundary where actin assembles (V = V0 inward, A = 1, e = e_b):
        R = 1 for radial geometries, the whole boundary otherwise."""
        if self.radial:
            return np.isclose(x[0], 1.0)
        return np.full(x.shape[1], True)

    def centre(self, x):
        """Marker of the symmetry centre R = 0 (radial geometries), where V = 0."""
        return np.isclose(x[0], 0.0)

    def inward(self, x):
        """Unit direction of the boundary velocity at points x (shape (3, n)):
        -1 (the radial component) for radial geometries, else towards the centre
        (the supplement's Eq. 33 read as 'radially inward'; -n on a sphere)."""
        if self.radial:
            return -np.ones(x.shape[1])
        d = self.centre_point[: self.dim, None] - x[: self.dim]
        norm = np.linalg.norm(d, axis=0)
        return d / np.where(norm > 0, norm, 1.0)

    @property
    def steady_solver(self):
        """The default way to a steady state here: Newton, except on 3D meshes,
        where one LU factorisation of the coupled Jacobian (vector P2 x P1 x P1)
        was measured at 1.7 s for 8k unknowns (ball, h = 1/4) against 0.08 s
        for 21k on the 2D square: there the pseudo-time loop, whose velocity
        matrix is factorised once, is cheaper."""
        return "pseudo-time" if (not self.radial and self.dim == 3) else "newton"

    @property
    def newton_globalisation(self):
        """How Newton gets near a steady state from the uniform state, in the
        order tried (see dolfinx_halo.steady): radial systems are cheap to
        factorise, so pseudo-transient continuation (one factorisation a
        step) first; on meshes a factorisation of the coupled Jacobian costs
        ~20 time steps (unit square, 82k unknowns: 1.7 s against 70 ms), so
        the time loop first, to loose rates (WARM_TOL), then Newton."""
        return ("ptc", "pseudo-time") if self.radial else ("pseudo-time", "ptc")

    @property
    def pseudo_time_cfl(self):
        """Courant number of pseudo-time steps: 16 radial, 4 on meshes (16 did not settle on the square)."""
        return 16.0 if self.radial else 4.0

    def radius(self):
        """Length of the ray from the centre to the boundary along +x."""
        return self.extent[0] / 2 if self.shape == "box" else 1.0


def ball_mesh(comm, dim, h):
    """Unstructured mesh of the unit disk (dim 2) or ball (dim 3) with gmsh, made on
    rank 0 and distributed by dolfinx."""
    import gmsh

    from .compat import gmsh_model_to_mesh

    gmsh.initialize()
    gmsh.option.setNumber("General.Terminal", 0)
    if comm.rank == 0:
        gmsh.model.add("droplet")
        tag = gmsh.model.occ.addDisk(0, 0, 0, 1, 1) if dim == 2 else gmsh.model.occ.addSphere(0, 0, 0, 1)
        gmsh.model.occ.synchronize()
        gmsh.model.addPhysicalGroup(dim, [tag], 1)
        gmsh.option.setNumber("Mesh.CharacteristicLengthMin", h)
        gmsh.option.setNumber("Mesh.CharacteristicLengthMax", h)
        gmsh.model.mesh.generate(dim)
    mesh = gmsh_model_to_mesh(gmsh.model, comm, 0, dim)
    gmsh.finalize()
    return mesh


GEOMETRIES = {
    g.name: g
    for g in (
        Geometry("strip", 1, True, "the strip -1 < x < 1, symmetric about x = 0 (d = 1)"),
        Geometry("cylinder", 2, True, "the radially symmetric disk / cylinder (d = 2)"),
        Geometry("sphere", 3, True, "the radially symmetric sphere (d = 3)"),
        Geometry("square", 2, False, "the unit square [0,1]^2, boundary velocity towards its centre",
                 "box", (1.0, 1.0)),
        Geometry("rectangle", 2, False, "the rectangle [0,2]x[0,1], boundary velocity towards its centre",
                 "box", (2.0, 1.0)),
        Geometry("disk", 2, False, "the unit disk (gmsh mesh), boundary velocity -V0 n", "ball"),
        Geometry("ball", 3, False, "the unit ball (gmsh mesh), boundary velocity -V0 n", "ball"),
    )
}


def get_geometry(name):
    try:
        return GEOMETRIES[name]
    except KeyError:
        raise ValueError(f"unknown geometry {name!r}; choose from {', '.join(GEOMETRIES)}") from None
