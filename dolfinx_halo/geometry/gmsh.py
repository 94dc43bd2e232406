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

import copy
from typing import Any, Callable

import numpy as np

from ..compat import gmsh_model_to_mesh, refine_cells, settle_coordinate_element
from ..evaluation import shell_means, smoothed_maximum, sphere_directions
from ..exact import density_alpha0
from . import shipped
from .base import Geometry


#: the graded mesh (module docstring): boundary cell / h, its growth inward; centre cell / h, its growth
EDGE_CELL, EDGE_GROWTH = 0.5, 0.3
CENTRE_CELL, CENTRE_GROWTH = 0.25, 0.5
#: cells (per its radius) of the radial mesh of demo_merge's small droplet (graded, steady)
SMALL_CELLS = 400
#: samples of the shell mean of A (the peak of a round droplet): radii, directions, the fit's window
SHELL_RADII, SHELL_DIRECTIONS, PEAK_WINDOW = 201, {2: 128, 3: 300}, 0.1


def graded_size(h) -> str:
    """The cell size of the graded mesh at a point, as a gmsh MathEval expression."""
    r = "Sqrt(x*x + y*y + z*z)"
    return (f"Min({h}, Max({h * CENTRE_CELL}, {CENTRE_GROWTH} * {r}), "
            f"{h * EDGE_CELL} + {EDGE_GROWTH} * (1 - {r}))")


def gmsh_mesh(comm, dim, h, add_shape, size=None) -> Any:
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


#: the sectors of the unit disk a mesh may cover: the box (x, y, width, height) it is cut by, its
#: share of the disk, the range of polar angles it spans, and its mirror lines as
#: (component of V that vanishes there, coordinate that is 0 there)
SECTORS = {None: (None, 1.0, (0.0, 2 * np.pi), ()),
           "half": ((-1.0, 0.0, 2.0, 1.0), 0.5, (0.0, np.pi), ((1, 1),)),
           "quarter": ((0.0, 0.0, 1.0, 1.0), 0.25, (0.0, np.pi / 2), ((1, 1), (0, 0)))}


def disk_shape(sector) -> Callable[[Any], int]:
    """add_shape(occ) of the unit disk, or of its ``sector`` (SECTORS)."""
    def add(occ) -> int:
        disk = occ.addDisk(0, 0, 0, 1, 1)
        box = SECTORS[sector][0]
        if box is None:
            return disk
        cut, _ = occ.intersect([(2, disk)], [(2, occ.addRectangle(box[0], box[1], 0, box[2], box[3]))])
        return cut[0][1]
    return add


class Ball(Geometry):
    """The unit disk (dim 2) or ball (dim 3); in 2D also a half or quarter of the disk
    (``sector``), the rest of it by mirror symmetry (V.n = 0 on the cut lines: exact for
    states with the symmetry, such as demo_merge's two halos)."""

    #: the droplet's radius (with_extent; its mesh is the unit droplet's, scaled: ``cells`` per radius)
    size = 1.0

    def __init__(self, name, dim, description, sector=None):
        if sector is not None and dim != 2:
            raise ValueError("only the disk is cut into sectors")
        self.name, self.dim, self.description, self.sector = name, dim, description, sector

    def identity(self) -> tuple[Any, ...]:
        return (*super().identity(), self.size) if self.size != 1.0 else super().identity()

    def with_extent(self, extent) -> "Ball":
        """The droplet of radius ``extent[0]``."""
        scaled = copy.copy(self)
        scaled.size = float(extent[0])
        return scaled

    def radius(self) -> float:
        return self.size

    def core_radius(self, cells, core_cells) -> float:
        return self.size * core_cells / cells

    def create_mesh(self, comm, cells) -> Any:
        """The graded gmsh mesh of ``cells``; the shipped one where there is one (shipped.py:
        both Debian releases then compute on one mesh)."""
        mesh = shipped.read(comm, self.mesh_dim, self.sector, cells)
        if mesh is None:
            shape = disk_shape(self.sector) if self.mesh_dim == 2 else (lambda occ: occ.addSphere(0, 0, 0, 1))
            mesh = gmsh_mesh(comm, self.mesh_dim, 1.0 / cells, shape, graded_size(1.0 / cells))
        if self.size != 1.0:
            mesh.geometry.x[:] *= self.size
        return mesh

    def velocity_degree(self, degree) -> int:
        """degree on a 3D mesh (the ball, at demo_ball's parameters, 10 cells: P1 V gave 54k
        unknowns, 24 s, peak A and R 0.5 % and 0.06 % from the sphere's; P2 V 245k unknowns,
        128 s, 0.3 % and 0.8 %, the velocity's LU alone 40 s), degree + 1 on a 2D one."""
        return degree if self.mesh_dim == 3 else degree + 1

    def h_boundary(self, cells) -> float:
        return self.size * EDGE_CELL / cells

    def estimated_unknowns(self, cells, degree, vdegree) -> float:
        """The uniform estimate, doubled for the graded boundary shell and centre."""
        return 2 * SECTORS[self.sector][1] * super().estimated_unknowns(cells, degree, vdegree)

    def family_mesh(self, comm, cells, doublings) -> Any:
        """The gmsh mesh of ``cells`` refined uniformly ``doublings`` times, each time its new
        boundary nodes moved onto the unit sphere: nested meshes, whose error falls smoothly
        (separate gmsh meshes of 16, 32, 64 cells gave demo_merge's disk merge times 1.02643,
        1.03087, 1.03065: not a sequence that extrapolates)."""
        mesh = self.create_mesh(comm, cells)
        sagitta = (EDGE_CELL / cells) ** 2 / 2  # nodes this close to the sphere are on it
        for _ in range(doublings):
            n = mesh.topology.index_map(mesh.topology.dim).size_local
            mesh = refine_cells(mesh, np.arange(n, dtype=np.int32))
            x = mesh.geometry.x
            r = np.linalg.norm(x, axis=1) / self.size
            onto = r > 1.0 - sagitta
            x[onto] /= r[onto, None]
        return mesh

    def symmetry_conditions(self) -> tuple[tuple[int, Callable[..., np.ndarray]], ...]:
        """V_y = 0 on y = 0 (half and quarter), V_x = 0 on x = 0 (quarter)."""
        return tuple((i, lambda x, k=k: np.isclose(x[k], 0.0)) for i, k in SECTORS[self.sector][3])

    def unfold(self, coords) -> list[np.ndarray]:
        """The sector and its mirror images: the whole disk."""
        out = [coords]
        for _, k in SECTORS[self.sector][3]:
            mirrored = [c.copy() for c in out]
            for c in mirrored:
                c[..., k] = -c[..., k]
            out += mirrored
        return out

    def shell_directions(self) -> tuple[np.ndarray, np.ndarray | None]:
        """(directions (n, 3), weights) of the shell mean: even on the circle (the sector's
        arc) or the sphere."""
        n = SHELL_DIRECTIONS[self.dim]
        if self.dim == 3:
            return sphere_directions(3, n), None
        lo, hi = SECTORS[self.sector][2]
        t = lo + (hi - lo) * (np.arange(n) + 0.5) / n
        return np.stack([np.cos(t), np.sin(t), np.zeros(n)], axis=1), None

    def peak(self, A) -> dict[str, Any]:
        """The maximum over R of the shell mean of A (its mean over the circle or sphere of
        radius R, SHELL_DIRECTIONS samples, at SHELL_RADII radii), located by a quartic fit
        within PEAK_WINDOW (evaluation.smoothed_maximum); the largest node value beside it.
        The node maximum does not converge in h: on the ball it is the largest of many
        values on the peak's shell, each off by the mesh's own error."""
        out = super().peak(A)
        radii = self.size * np.linspace(0.0, 1.0 - 1e-9, SHELL_RADII)
        means = shell_means(A, self.centre_point, radii, *self.shell_directions())
        inside = np.isfinite(means)  # the faceted boundary lies inside the unit sphere
        out["peak_A"], out["peak_r"] = smoothed_maximum(radii[inside], means[inside], self.size * PEAK_WINDOW)
        out["peak_definition"] = "shell mean"
        return out

    def two_halos(self) -> dict[str, Any]:
        """The droplet of half the radius R (the radial reduction: its halo is radially
        symmetric), its copies centred at (-R/2, 0, 0) and (R/2, 0, 0), touching at the centre."""
        half = self.size / 2
        return {"geometry": "cylinder" if self.dim == 2 else "sphere", "extent": (half,), "cells": SMALL_CELLS,
                "centres": ((-half, 0.0, 0.0), (half, 0.0, 0.0))}

    def mean_influx(self, V0) -> float:
        """d V0 / R (|dOmega| / |Omega| = d / R for the ball of radius R)."""
        return self.dim * V0 / self.size

    def exact_density(self, params, r) -> np.ndarray | None:
        if self.size != 1.0 or params["alpha"] != 0 or params["M"] != 0 or params["Gamma"] == self.dim * params["V0"]:
            return None
        return density_alpha0(np.asarray(r), params["Gamma"], params["V0"], params["B"], self.dim)


DISK = Ball("disk", 2, "the unit disk (gmsh mesh), boundary velocity -V0 n")
QUARTER_DISK = Ball("quarter_disk", 2, "the quarter x, y >= 0 of the unit disk (gmsh mesh), mirror-symmetric "
                    "about x = 0 and y = 0 (for symmetric states), boundary velocity -V0 n", "quarter")
BALL = Ball("ball", 3, "the unit ball (gmsh mesh), boundary velocity -V0 n")
DISK.merge_family = QUARTER_DISK.merge_family = {"geometry": "quarter_disk", "cells": 32, "quick": 32, "rtol": 1e-4}
BALL.merge_family = {"geometry": "half_ball_axisymmetric", "cells": 24, "quick": 24, "rtol": 1e-5, "rtol_factor": 2.0}
