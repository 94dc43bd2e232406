"""Rectangles [0, Lx] x [0, Ly] (the square and the 2 x 1 rectangle), crossed
triangle grids from dolfinx, the boundary velocity towards the centre."""

from typing import Any, Callable

import numpy as np
from dolfinx import mesh as dmesh

from ..compat import settle_coordinate_element
from ..evaluation import triangle_interpolator
from ..io.checkpoint import lookup
from .base import Geometry


class Box(Geometry):
    """The rectangle [0, Lx] x [0, Ly]; ``cells`` across the unit length."""

    def __init__(self, name, description, extent=(1.0, 1.0)):
        self.name, self.description, self.extent = name, description, tuple(float(v) for v in extent)

    def identity(self) -> tuple[Any, ...]:
        return (*super().identity(), self.extent)

    def with_extent(self, extent) -> "Box":
        return Box(self.name, self.description, extent)

    def create_mesh(self, comm, cells) -> Any:
        n = [max(1, round(cells * L)) for L in self.extent]
        mesh = dmesh.create_rectangle(comm, [[0.0, 0.0], list(self.extent)], n, dmesh.CellType.triangle,
                                      diagonal=dmesh.DiagonalType.crossed)
        return settle_coordinate_element(mesh)

    @property
    def centre_point(self) -> np.ndarray:
        return np.array([self.extent[0] / 2, self.extent[1] / 2, 0.0])

    def radius(self) -> float:
        return self.extent[0] / 2

    def two_halos(self) -> dict[str, Any]:
        """The box of half the edges, its copies side by side along x (the paper's Fig. 6)."""
        Lx, Ly = self.extent
        return {"geometry": "square", "extent": (Lx / 2, Ly / 2), "cells": None,
                "centres": ((Lx / 4, Ly / 2, 0.0), (3 * Lx / 4, Ly / 2, 0.0))}

    def holds(self, x) -> np.ndarray:
        eps = 1e-12
        return np.all((x[:, :2] >= -eps) & (x[:, :2] <= np.array(self.extent) + eps), axis=1)

    def field_reader(self, data, name) -> Callable[[np.ndarray], np.ndarray]:
        """The stored dof values where the points are the checkpoint's dofs (the same crossed
        grid: exact on any partition), else its P1 field on its triangles."""
        x_stored, values = data[name]
        vertices, cells = data["mesh"]

        def field(points) -> np.ndarray:
            try:
                return lookup(x_stored, values, points)[:, 0]
            except ValueError:  # not the stored nodes: a refined or another mesh
                at_vertices = lookup(x_stored, values, vertices)[:, 0]
                return triangle_interpolator(vertices, cells, at_vertices)(points)

        return field

    def mean_influx(self, V0) -> float:
        """A side of length a at distance b/2 from the centre takes in
        int V0 (b/2) / sqrt(s^2 + b^2/4) ds = V0 b asinh(a / b)."""
        Lx, Ly = self.extent
        return 2 * V0 * (Ly * np.arcsinh(Lx / Ly) + Lx * np.arcsinh(Ly / Lx)) / (Lx * Ly)


SQUARE = Box("square", "the unit square [0,1]^2, boundary velocity towards its centre")
RECTANGLE = Box("rectangle", "the rectangle [0,2]x[0,1], boundary velocity towards its centre", (2.0, 1.0))
