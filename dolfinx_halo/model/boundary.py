"""Boundary data: where the Dirichlet conditions of V, A and e hold."""

from typing import Any

import numpy as np
from dolfinx import fem
from dolfinx import mesh as dmesh
from petsc4py import PETSc


def velocity_bcs(geometry, space, V_b, outer_facets, collapsed=None) -> list[Any]:
    """V = V_b on the assembling boundary and V = 0 where the geometry pins it
    (``space`` may be a subspace of a mixed space, ``collapsed`` its collapse)."""
    mesh = space.mesh
    fdim = mesh.topology.dim - 1
    where = (space, collapsed) if collapsed is not None else space
    bcs = [fem.dirichletbc(V_b, fem.locate_dofs_topological(where, fdim, outer_facets),
                           *((space,) if collapsed is not None else ()))]
    pinned = geometry.pinned_velocity()
    if pinned is not None:
        dofs = fem.locate_dofs_topological(space, fdim, locate_facets(mesh, pinned))
        bcs.append(fem.dirichletbc(PETSc.ScalarType(0.0), dofs, space))
    for i, marker in geometry.symmetry_conditions():  # V_i = 0 on a mirror line
        dofs = fem.locate_dofs_topological(space.sub(i), fdim, locate_facets(mesh, marker))
        bcs.append(fem.dirichletbc(PETSc.ScalarType(0.0), dofs, space.sub(i)))
    return bcs


def locate_facets(mesh, marker) -> np.ndarray:
    return dmesh.locate_entities_boundary(mesh, mesh.topology.dim - 1, marker)
