"""The unit disk and the unit ball, unstructured gmsh meshes made on rank 0 and
distributed by dolfinx, the boundary velocity -V0 n.

The mesh of ``cells`` (h = 1 / cells) is graded: cells of h EDGE_CELL at the
boundary, growing inward by EDGE_GROWTH (h = h EDGE_CELL + EDGE_GROWTH (1 - r)),
and toward the centre, where the flow stagnates and a halo's A has its zero
(A ~ r^p), cells h = max(h CENTRE_CELL, CENTRE_GROWTH r). Measured on the ball
(docs/numerics.md, "Round droplets"): the strain balance's defect sits in the
boundary cells (the Dirichlet data take the test function 1 out of the space),
so the boundary grading is what makes it pass; the centre grading removes the
undershoot of A at its zero."""

import numpy as np

from ..compat import gmsh_model_to_mesh, settle_coordinate_element
from ..evaluation import shell_means, smoothed_maximum, sphere_directions
from ..exact import density_alpha0
from .base import Geometry


#: the graded mesh (module docstring): boundary cell / h, its growth inward; centre cell / h, its growth
EDGE_CELL, EDGE_GROWTH = 0.5, 0.3
CENTRE_CELL, CENTRE_GROWTH = 0.25, 0.5
#: samples of the shell mean of A (the peak of a round droplet): radii, directions, the fit's window
SHELL_RADII, SHELL_DIRECTIONS, PEAK_WINDOW = 201, {2: 128, 3: 300}, 0.1


def graded_size(h):
    """The cell size of the graded mesh at a point, as a gmsh MathEval expression."""
    r = "Sqrt(x*x + y*y + z*z)"
    return (f"Min({h}, Max({h * CENTRE_CELL}, {CENTRE_GROWTH} * {r}), "
            f"{h * EDGE_CELL} + {EDGE_GROWTH} * (1 - {r}))")


def gmsh_mesh(comm, dim, h, add_shape, size=None):
    """Mesh of size ``h`` (or the MathEval expression ``size``) of the gmsh shape that
    ``add_shape(occ)`` adds (returns its tag), on rank 0."""
    import gmsh

    gmsh.initialize()
    gmsh.option.setNumber("General.Terminal", 0)
    if comm.rank == 0:
        gmsh.model.add("droplet")
        tag = add_shape(gmsh.model.occ)
        gmsh.model.occ.synchronize()
        gmsh.model.addPhysicalGroup(dim, [tag], 1)
        if size is None:
            gmsh.option.setNumber("Mesh.CharacteristicLengthMin", h)
            gmsh.option.setNumber("Mesh.CharacteristicLengthMax", h)
        else:
            field = gmsh.model.mesh.field.add("MathEval")
            gmsh.model.mesh.field.setString(field, "F", size)
            gmsh.model.mesh.field.setAsBackgroundMesh(field)
            for option in ("MeshSizeFromPoints", "MeshSizeFromCurvature", "MeshSizeExtendFromBoundary"):
                gmsh.option.setNumber(f"Mesh.{option}", 0)
        gmsh.model.mesh.generate(dim)
    mesh = gmsh_model_to_mesh(gmsh.model, comm, 0, dim)
    gmsh.finalize()
    return settle_coordinate_element(mesh)


class Ball(Geometry):
    """The unit disk (dim 2) or ball (dim 3)."""

    def __init__(self, name, dim, description):
        self.name, self.dim, self.description = name, dim, description

    @property
    def steady_solver(self):
        """Pseudo-time in 3D: one LU factorisation of the coupled Jacobian (vector
        P2 x P1 x P1) took 1.7 s for 8k unknowns (ball, h = 1/4), against 0.08 s
        for 21k on the 2D square; the time loop factorises its velocity matrix once."""
        return "pseudo-time" if self.dim == 3 else "newton"

    def create_mesh(self, comm, cells):
        shape = (lambda occ: occ.addDisk(0, 0, 0, 1, 1)) if self.dim == 2 else (lambda occ: occ.addSphere(0, 0, 0, 1))
        return gmsh_mesh(comm, self.dim, 1.0 / cells, shape, graded_size(1.0 / cells))

    def velocity_degree(self, degree):
        """degree in 3D (the ball, at demo_ball's parameters, 10 cells: P1 V gave 54k unknowns,
        24 s, peak A and R 0.5 % and 0.06 % from the sphere's; P2 V 245k unknowns, 128 s, 0.3 %
        and 0.8 %, the velocity's LU alone 40 s), degree + 1 in 2D."""
        return degree if self.dim == 3 else degree + 1

    def h_boundary(self, cells):
        return EDGE_CELL / cells

    def estimated_unknowns(self, cells, degree, vdegree):
        """The uniform estimate, doubled for the graded boundary shell and centre."""
        return 2 * super().estimated_unknowns(cells, degree, vdegree)

    def peak(self, A):
        """The maximum over R of the shell mean of A (its mean over the circle or sphere of
        radius R, SHELL_DIRECTIONS samples, at SHELL_RADII radii), located by a quartic fit
        within PEAK_WINDOW (evaluation.smoothed_maximum); the largest node value beside it.
        The node maximum does not converge in h: on the ball it is the largest of many
        values on the peak's shell, each off by the mesh's own error."""
        out = super().peak(A)
        radii = np.linspace(0.0, 1.0 - 1e-9, SHELL_RADII)
        means = shell_means(A, self.centre_point, radii, sphere_directions(self.dim, SHELL_DIRECTIONS[self.dim]))
        inside = np.isfinite(means)  # the faceted boundary lies inside the unit sphere
        out["peak_A"], out["peak_r"] = smoothed_maximum(radii[inside], means[inside], PEAK_WINDOW)
        out["peak_definition"] = "shell mean"
        return out

    def mean_influx(self, V0):
        """d V0 (|dOmega| / |Omega| = d for the unit ball)."""
        return self.dim * V0

    def exact_density(self, params, r):
        if params["alpha"] != 0 or params["M"] != 0 or params["Gamma"] == self.dim * params["V0"]:
            return None
        return density_alpha0(np.asarray(r), params["Gamma"], params["V0"], params["B"], self.dim)


DISK = Ball("disk", 2, "the unit disk (gmsh mesh), boundary velocity -V0 n")
BALL = Ball("ball", 3, "the unit ball (gmsh mesh), boundary velocity -V0 n")
