"""The unit disk and the unit ball, unstructured gmsh meshes made on rank 0 and
distributed by dolfinx, the boundary velocity -V0 n."""

import numpy as np

from ..compat import gmsh_model_to_mesh, settle_coordinate_element
from ..exact import density_alpha0
from .base import Geometry


def gmsh_mesh(comm, dim, h, add_shape):
    """Mesh of size ``h`` of the gmsh shape that ``add_shape(occ)`` adds (returns its tag), on rank 0."""
    import gmsh

    gmsh.initialize()
    gmsh.option.setNumber("General.Terminal", 0)
    if comm.rank == 0:
        gmsh.model.add("droplet")
        tag = add_shape(gmsh.model.occ)
        gmsh.model.occ.synchronize()
        gmsh.model.addPhysicalGroup(dim, [tag], 1)
        gmsh.option.setNumber("Mesh.CharacteristicLengthMin", h)
        gmsh.option.setNumber("Mesh.CharacteristicLengthMax", h)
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
        if self.dim == 2:
            return gmsh_mesh(comm, 2, 1.0 / cells, lambda occ: occ.addDisk(0, 0, 0, 1, 1))
        return gmsh_mesh(comm, 3, 1.0 / cells, lambda occ: occ.addSphere(0, 0, 0, 1))

    def mean_influx(self, V0):
        """d V0 (|dOmega| / |Omega| = d for the unit ball)."""
        return self.dim * V0

    def exact_density(self, params, r):
        if params["alpha"] != 0 or params["M"] != 0 or params["Gamma"] == self.dim * params["V0"]:
            return None
        return density_alpha0(np.asarray(r), params["Gamma"], params["V0"], params["B"], self.dim)


DISK = Ball("disk", 2, "the unit disk (gmsh mesh), boundary velocity -V0 n")
BALL = Ball("ball", 3, "the unit ball (gmsh mesh), boundary velocity -V0 n")
