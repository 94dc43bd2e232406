"""Radially symmetric droplets: the strip (d = 1), the cylinder (d = 2) and the
sphere (d = 3), in the distance R from the centre, solved with the radial
operators of :mod:`dolfinx_halo.forms.operators` (the volume element
omega_d R^(d-1), V the radial component).

Two meshes. 'uniform': the interval [0, 1] in ``cells`` cells, V pinned at
R = 0. 'graded' (steady states, by default): [R_MIN, 1], cells growing
geometrically by GRADING from R_MIN (a cell of size (q - 1) r at r) until they
reach 1 / ``cells``, then uniform. Where the flow piles actin into the centre
the density is singular there (A ~ r^p, p < 0, when d V0 > Gamma at alpha = 0)
and no node value at R = 0 is a number of the model: the graded mesh leaves the
centre out (the flow leaves the domain into it: no condition on A and e; the
force balance takes the traction of the stagnation flow there) and resolves the
power law down to R_MIN (docs/numerics.md, "Singular centres"). 'focused'
(time-dependent runs that concentrate A at the centre): [0, 1] with V pinned at
R = 0 as on the uniform mesh, the cells growing geometrically by GRADING from
FOCUS_CELL_AT_40 * 40 / ``cells`` at R = 0 until they reach 1 / ``cells``. The
graded and focused meshes are also graded toward R = 1 when the case's boundary
layer needs it (:meth:`Radial.resolving_layer`)."""

import os
from typing import Any, Callable

import numpy as np
from dolfinx import mesh as dmesh

from ..compat import interval_mesh, settle_coordinate_element
from ..evaluation import radial_profile
from ..exact import density_alpha0
from dolfinx_halo.forms import SPHERE_AREA
from dolfinx_halo.forms import Radial as RadialOperators
from ..io.files import read_csv
from .base import Geometry
from .radial_fields import set_fields
from .radial_nodes import focused_nodes, graded_nodes

#: the graded mesh: its inner end, and the ratio of successive cells (the error of the power law
#: is about 0.07 p (p - 1) (q - 1)^2: below 1e-3 for every p > -3 at q = 1.03)
R_MIN, GRADING = 1e-4, 1.03
#: the graded mesh toward R = 1 when the boundary layer (width w = V0 / max(1, Gamma)) is thinner
#: than the cells: the cell at R = 1 is min(1, w / EDGE_RESOLUTION) / cells (16 cells across the
#: layer at 40 cells, twice as many at twice the cells), the cells growing inward by EDGE_GRADING
EDGE_RESOLUTION, EDGE_GRADING = 0.4, 1.08
#: the focused mesh (time-dependent runs): its cell at R = 0 at 40 cells (halved with every doubling
#: of the cells), the cells growing outward by GRADING; a collapse into the centre is resolved
#: until its core is a few such cells wide
FOCUS_CELL_AT_40 = 1e-6
MESHES = ("uniform", "graded", "focused")


#: the largest mesh whose nodes the memory check makes (beyond, its cells are scaled)
ESTIMATE_CELLS = 100_000


class Radial(Geometry):
    """The d-dimensional ball reduced to R in [0, 1]."""

    radial = True
    banded = True
    coordinate_field = "R"

    def __init__(self, name, dim, description, mesh_kind="uniform", r_min=R_MIN, layer=None, radius=1.0):
        if mesh_kind not in MESHES:
            raise ValueError(f"a radial mesh is one of {', '.join(MESHES)}, not {mesh_kind!r}")
        self.name, self.dim, self.description = name, dim, description
        self.mesh_kind, self.r_min, self.layer, self.size = mesh_kind, r_min, layer, float(radius)

    def _with(self, **changes):
        args = {"mesh_kind": self.mesh_kind, "r_min": self.r_min, "layer": self.layer, "radius": self.size}
        return Radial(self.name, self.dim, self.description, **{**args, **changes})

    def identity(self) -> tuple[Any, ...]:
        graded = {"graded": (self.r_min, self.layer), "focused": (self.layer,)}.get(self.mesh_kind, ())
        return (*super().identity(), self.mesh_kind) + graded + ((self.size,) if self.size != 1.0 else ())

    def family(self) -> tuple[Any, ...]:
        return (*super().identity(), self.mesh_kind) + ((self.r_min,) if self.mesh_kind == "graded" else ()) + (
            (self.size,) if self.size != 1.0 else ())

    def meshed(self, mesh_kind) -> "Radial":
        return self._with(mesh_kind=mesh_kind)

    def with_inner_end(self, r_min) -> "Radial":
        """The graded mesh reaching in to ``r_min`` (of the unit radius)."""
        return self._with(mesh_kind="graded", r_min=r_min)

    def with_extent(self, extent) -> "Radial":
        """The droplet of radius ``extent[0]`` (its mesh the unit droplet's, scaled)."""
        return self._with(radius=float(extent[0]))

    def radius(self) -> float:
        return self.size

    def resolving_layer(self, params) -> "Radial":
        """The graded mesh also graded toward R = 1 for the boundary layer of width
        V0 / max(1, Gamma) of ``params`` (where it is thinner than EDGE_RESOLUTION
        cells need; the uniform mesh is returned as it is)."""
        if self.mesh_kind == "uniform":
            return self
        return self._with(layer=float(params.V0 / max(1.0, params.Gamma)))

    def _edge_cell(self, cells):
        if self.mesh_kind == "uniform" or self.layer is None:
            return 1.0 / cells
        return min(1.0, self.layer / self.size / EDGE_RESOLUTION) / cells

    @property
    def inner_end(self) -> float | None:  # type: ignore[override]
        """r_min (times the radius) of a graded mesh (None: the uniform mesh reaches the centre)."""
        return self.r_min * self.size if self.mesh_kind == "graded" else None

    def nodes(self, cells) -> np.ndarray:
        """The mesh's nodes: the unit droplet's, times its radius (``cells`` per radius)."""
        if self.mesh_kind == "uniform":
            return self.size * np.linspace(0.0, 1.0, int(cells) + 1)
        h_edge = self._edge_cell(cells)
        h_edge = h_edge if h_edge < 1.0 / cells else None
        if self.mesh_kind == "focused":
            return self.size * focused_nodes(FOCUS_CELL_AT_40 * 40.0 / cells, GRADING, 1.0 / cells, h_edge, EDGE_GRADING)
        return self.size * graded_nodes(self.r_min, GRADING, 1.0 / cells, h_edge, EDGE_GRADING)

    def h_boundary(self, cells) -> float:
        """The cell at the boundary."""
        return self.size * self._edge_cell(cells)

    def create_mesh(self, comm, cells) -> Any:
        if self.mesh_kind != "uniform":
            return interval_mesh(comm, self.nodes(cells))
        return settle_coordinate_element(dmesh.create_interval(comm, int(cells), [0.0, self.size]))

    def core_radius(self, cells, core_cells) -> float:
        """None left out on the graded mesh (it resolves the centre to r_min); ``core_cells``
        cells on the others (the focused mesh's at R = 0)."""
        if self.mesh_kind == "graded":
            return 0.0
        if self.mesh_kind == "uniform":
            return self.size * core_cells / cells
        nodes = self.nodes(cells)
        return float(np.interp(core_cells, np.arange(len(nodes)), nodes))

    def distance_expression(self, ops) -> Any:
        return ops.r

    def volume_weight(self, x) -> np.ndarray:
        return SPHERE_AREA[self.dim] * np.asarray(x)[:, 0] ** (self.dim - 1)

    def operators(self, mesh, degree) -> Any:
        """Radial operators, the quadrature exact for degree ``degree`` products
        times the weight R^(d-1)."""
        return RadialOperators(mesh, self.dim, quadrature_degree=2 * degree + self.dim, inner=self.inner_end)

    def velocity_shape(self, mesh) -> None:
        """A scalar: the radial component of V."""
        return None

    def pinned_velocity(self) -> Callable[[np.ndarray], np.ndarray] | None:
        """The symmetry centre R = 0, where V = 0 (a graded mesh has no node there)."""
        return None if self.mesh_kind == "graded" else (lambda x: np.isclose(x[0], 0.0, rtol=0.0, atol=1e-14))

    def assembling_boundary(self, x) -> np.ndarray:
        """R = the radius."""
        return np.isclose(x[0], self.size)

    def inward(self, x) -> np.ndarray:
        """-1: the radial component of the boundary velocity."""
        return -np.ones(x.shape[1])

    def mean_influx(self, V0) -> float:
        """d V0 / radius: the boundary of the ball of radius R has |dOmega| / |Omega| = d / R."""
        return self.dim * V0 / self.size

    def exact_density(self, params, r) -> np.ndarray | None:
        if self.size != 1.0 or params["alpha"] != 0 or params["M"] != 0 or params["Gamma"] == self.dim * params["V0"]:
            return None
        return density_alpha0(np.asarray(r), params["Gamma"], params["V0"], params["B"], self.dim)

    draws_profile = True

    @property
    def draws_frames(self) -> bool:
        return False

    def profile(self, functions, samples=None) -> dict[str, np.ndarray] | None:
        """At the dofs of the first function's space (all must share it)."""
        return radial_profile(functions)

    def read_fields(self, folder) -> dict[str, np.ndarray]:
        """From profile.csv (the P1 profile at the dofs, sorted by R): the interval's nodes and
        cells, A, e and the radial velocity V."""
        prof = read_csv(os.path.join(folder, "profile.csv"))
        r = prof["r"]
        x = np.column_stack([r, np.zeros_like(r), np.zeros_like(r)])
        cells = np.column_stack([np.arange(len(r) - 1), np.arange(1, len(r))])
        return {"x": x, "cells": cells, "A": prof["A"], "e": prof["e"], "V": prof["V"]}

    def holds(self, x) -> np.ndarray:
        return self.distance_from_centre(x) <= self.size + 1e-12

    def field_reader(self, data, name) -> Callable[[np.ndarray], np.ndarray]:
        """points -> the stored profile interpolated linearly at their distance from the centre."""
        x_stored, values = data[name]
        order = np.argsort(x_stored[:, 0])
        r, v = x_stored[order, 0], values[order, 0]
        return lambda points: np.interp(self.distance_from_centre(points), r, v)

    def outflux_per_volume(self, fields, u) -> float:
        """The flux of u into the centre a graded mesh leaves out, -V u J at r_min, per volume
        of the droplet (0 on the uniform mesh: V = 0 at R = 0)."""
        r0 = fields["x"][0, 0]
        if r0 <= 0:
            return 0.0
        volume = SPHERE_AREA[self.dim] * self.size ** self.dim / self.dim
        return -fields["V"][0] * u[0] * SPHERE_AREA[self.dim] * r0 ** (self.dim - 1) / volume

    def transfer(self, source, target) -> bool:
        """Linear interpolation in R of the source's state (collective)."""
        columns = source.comm.bcast(radial_profile(source.state()), root=0)
        self.set_profile(target, columns)
        return True

    def set_profile(self, target, columns) -> None:
        """Set ``target``'s fields named in ``columns`` (radial_fields.set_fields)."""
        set_fields(target, columns)

    def estimated_unknowns(self, cells, degree, vdegree) -> int:
        # beyond ESTIMATE_CELLS the nodes are not made (1e9 cells took 24 s to refuse): the cells of
        # ESTIMATE_CELLS scaled, an upper estimate (the graded and edge cells grow with log(cells))
        n = len(self.nodes(min(cells, ESTIMATE_CELLS))) - 1
        n = n if cells <= ESTIMATE_CELLS else int(np.ceil(n * cells / ESTIMATE_CELLS))
        return (vdegree * n + 1) + 2 * (degree * n + 1)

    def max_ranks(self, cells) -> int:
        return len(self.nodes(cells)) - 1


STRIP = Radial("strip", 1, "the strip -1 < x < 1, symmetric about x = 0 (d = 1)")
CYLINDER = Radial("cylinder", 2, "the radially symmetric disk / cylinder (d = 2)")
SPHERE = Radial("sphere", 3, "the radially symmetric sphere (d = 3)")
