"""Coarse meshes shipped with the package: the gmsh meshes the round merges' families
are refined from (studies/merge/droplets.py: the quarter disk at 32 cells, the ball's
meridian quarter at 24), made once by gmsh 4.8.0 (Debian 12) and read on every release,
so that both compute on one mesh. Debian 13's gmsh 4.13.1 makes other meshes: on its own,
the ball's merge at 24 cells failed its checks and its family had no limit (the disk's
merge times moved by 1e-4). Any other mesh is made by gmsh where it runs."""

import os
from typing import Any

import numpy as np

from ..compat import cell_geometry_dofs, triangle_mesh

FOLDER = os.path.join(os.path.dirname(__file__), "meshes")


def path(sector, cells) -> str:
    """The file of the 2D mesh of ``sector`` of the unit disk (None: the whole) at ``cells``."""
    return os.path.join(FOLDER, f"disk_{sector or 'whole'}_{int(cells)}.npz")


def read(comm, dim, sector, cells) -> Any:
    """The shipped mesh of the unit disk's ``sector`` at ``cells``, or None where none is shipped."""
    if dim != 2 or not os.path.exists(path(sector, cells)):
        return None
    with np.load(path(sector, cells)) as data:
        x, cells_ = data["x"], data["cells"]
    return triangle_mesh(comm, x, cells_)


def write(mesh, sector, cells, maker) -> None:
    """Ship ``mesh`` (on one process) as the mesh of ``sector`` at ``cells``; ``maker`` says what made it."""
    if mesh.comm.size != 1:
        raise ValueError("a shipped mesh is written from one process")
    n = mesh.topology.index_map(mesh.topology.dim).size_local
    np.savez_compressed(path(sector, cells), x=mesh.geometry.x[:, :2].copy(),
                        cells=cell_geometry_dofs(mesh)[:n].astype(np.int64), maker=np.array(maker))
