"""The quarter [Lx/2, Lx] x [Ly/2, Ly] of a box, with the box's two mirror
symmetries as conditions on the cut lines (V.n = 0; A and e need none: no flow
crosses them). Exact for states with those symmetries, such as demo_merge's two
halos, at a quarter of the cost; it cannot show a state that breaks them: run
the whole box for that."""

from typing import Any, Callable

import numpy as np
from dolfinx import mesh as dmesh

from ..compat import settle_coordinate_element
from .box import Box


class Quarter(Box):
    """The quarter of ``Box(extent)`` at its (Lx, Ly) corner; ``cells`` across the unit length."""

    def identity(self) -> tuple[Any, ...]:
        return ("Quarter", self.name, self.extent)

    def with_extent(self, extent) -> "Quarter":
        return Quarter(self.name, self.description, extent)

    def create_mesh(self, comm, cells) -> Any:
        Lx, Ly = self.extent
        n = [max(1, round(cells * L / 2)) for L in self.extent]
        mesh = dmesh.create_rectangle(comm, [[Lx / 2, Ly / 2], [Lx, Ly]], n, dmesh.CellType.triangle,
                                      diagonal=dmesh.DiagonalType.crossed)
        return settle_coordinate_element(mesh)

    def assembling_boundary(self, x) -> np.ndarray:
        """The box's own boundary: x = Lx or y = Ly."""
        return np.isclose(x[0], self.extent[0]) | np.isclose(x[1], self.extent[1])

    def unfold(self, coords) -> list[np.ndarray]:
        """The quarter and its three mirror images: the whole box."""
        cx, cy = self.centre_point[:2]
        out = []
        for sx in (1, -1):
            for sy in (1, -1):
                c = coords.copy()
                c[..., 0] = cx + sx * (c[..., 0] - cx)
                c[..., 1] = cy + sy * (c[..., 1] - cy)
                out.append(c)
        return out

    def symmetry_conditions(self) -> tuple[tuple[int, Callable[[np.ndarray], np.ndarray]], ...]:
        """V_x = 0 on x = Lx/2, V_y = 0 on y = Ly/2."""
        cx, cy = self.centre_point[:2]
        return ((0, lambda x: np.isclose(x[0], cx)), (1, lambda x: np.isclose(x[1], cy)))


QUARTER_SQUARE = Quarter("quarter_square", "the quarter [1/2,1]^2 of the unit square, mirror-symmetric about "
                         "x = 1/2 and y = 1/2 (for symmetric states), boundary velocity towards the centre")
