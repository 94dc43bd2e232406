"""Radially symmetric droplets: the strip (d = 1), the cylinder (d = 2) and the
sphere (d = 3), on the interval [0, 1] in the distance R from the centre, solved
with the radial operators of :mod:`dolfinx_halo.forms.operators` (the volume
element omega_d R^(d-1), V the radial component, pinned at R = 0)."""

import os

import numpy as np
from dolfinx import mesh as dmesh

from ..compat import settle_coordinate_element
from ..evaluation import radial_profile
from ..forms import SPHERE_AREA
from ..forms import Radial as RadialOperators
from ..io.files import read_csv
from .base import Geometry

#: the finest radial mesh refinement goes to
MAX_RADIAL_CELLS = 6400


class Radial(Geometry):
    """The d-dimensional ball reduced to R in [0, 1]."""

    radial = True
    banded = True
    coordinate_field = "R"
    # radial systems are cheap to factorise: pseudo-transient continuation first
    newton_globalisation = ("ptc", "pseudo-time")
    pseudo_time_cfl = 16.0
    reruns_for_time_accuracy = True

    def __init__(self, name, dim, description):
        self.name, self.dim, self.description = name, dim, description

    def create_mesh(self, comm, cells):
        return settle_coordinate_element(dmesh.create_interval(comm, int(cells), [0.0, 1.0]))

    def distance_expression(self, ops):
        return ops.r

    def volume_weight(self, x):
        return SPHERE_AREA[self.dim] * np.asarray(x)[:, 0] ** (self.dim - 1)

    def operators(self, mesh, degree):
        """Radial operators, the quadrature exact for degree ``degree`` products
        times the weight R^(d-1)."""
        return RadialOperators(mesh, self.dim, quadrature_degree=2 * degree + self.dim)

    def velocity_shape(self, mesh):
        """A scalar: the radial component of V."""
        return None

    def pinned_velocity(self):
        """The symmetry centre R = 0, where V = 0."""
        return lambda x: np.isclose(x[0], 0.0)

    def assembling_boundary(self, x):
        """R = 1."""
        return np.isclose(x[0], 1.0)

    def inward(self, x):
        """-1: the radial component of the boundary velocity."""
        return -np.ones(x.shape[1])

    def mean_influx(self, V0):
        """d V0: the boundary R = 1 of the unit ball has |dOmega| / |Omega| = d."""
        return self.dim * V0

    draws_profile = True

    @property
    def draws_frames(self):
        return False

    def profile(self, functions, samples=None):
        """At the dofs of the first function's space (all must share it)."""
        return radial_profile(functions)

    def read_fields(self, folder):
        """From profile.csv (the P1 profile at the dofs, sorted by R): the interval's nodes and cells."""
        prof = read_csv(os.path.join(folder, "profile.csv"))
        r = prof["r"]
        x = np.column_stack([r, np.zeros_like(r), np.zeros_like(r)])
        cells = np.column_stack([np.arange(len(r) - 1), np.arange(1, len(r))])
        return x, cells, prof["A"], prof["e"]

    def default_refinement(self, steady):
        """Steady radial states refine by default: a doubling costs milliseconds."""
        return "auto" if steady else "off"

    def finer_cells(self, cells, asked):
        return 2 * cells if 2 * cells <= MAX_RADIAL_CELLS else None

    def transfer(self, source, target):
        """Linear interpolation in R of the coarse state (collective)."""
        columns = radial_profile({"A": source.A, "e": source.e, "V": source.velocity_in_Q()})
        columns = source.comm.bcast(columns, root=0)
        for u, name in ((target.A, "A"), (target.e, "e"), (target.V, "V")):
            x = u.function_space.tabulate_dof_coordinates()[:, 0]
            u.x.array[:] = np.interp(x, columns["r"], columns[name])
            u.x.scatter_forward()
        target.commit()
        return True

    def estimated_unknowns(self, cells, degree, vdegree):
        return (vdegree * cells + 1) + 2 * (degree * cells + 1)

    def max_ranks(self, cells):
        return cells


STRIP = Radial("strip", 1, "the strip -1 < x < 1, symmetric about x = 0 (d = 1)")
CYLINDER = Radial("cylinder", 2, "the radially symmetric disk / cylinder (d = 2)")
SPHERE = Radial("sphere", 3, "the radially symmetric sphere (d = 3)")
