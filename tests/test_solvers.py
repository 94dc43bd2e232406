"""Solver configuration: one solver's default options never leak into the next."""

from mpi4py import MPI

from dolfinx_halo.geometry import get_geometry
from dolfinx_halo.model import Model
from dolfinx_halo.parameters import Parameters


def test_defaults_do_not_leak_between_models():
    """A square model (iterative transport defaults) and then a radial one
    (direct solves) under the same prefixes: each keeps its own defaults."""
    square = Model(get_geometry("square"), Parameters(), 8, comm=MPI.COMM_SELF)
    sphere = Model(get_geometry("sphere"), Parameters(), 20, comm=MPI.COMM_SELF)
    assert square.time_step.strain.ksp.getType() == "gmres"
    assert sphere.time_step.strain.ksp.getType() == "preonly"
    assert sphere.time_step.density.ksp.getPC().getType() == "lu"
