"""Every difference between the dolfinx releases this package runs on.

Debian 12 ships dolfinx 0.5.2, Debian 13 ships 0.9.0. Features are detected,
not version numbers compared; nothing outside this module needs to know.
"""

from typing import Any

import dolfinx
import dolfinx.geometry
import numpy as np
from dolfinx import fem

DOLFINX_VERSION = dolfinx.__version__


def function_space(mesh, degree, shape=None, family="Lagrange") -> Any:
    """Lagrange space of the given degree: scalar, or vector of ``shape``."""
    if hasattr(fem, "functionspace"):  # >= 0.7
        element = (family, degree) if shape is None else (family, degree, tuple(shape))
        return fem.functionspace(mesh, element)
    if shape is None:
        return fem.FunctionSpace(mesh, (family, degree))
    return fem.VectorFunctionSpace(mesh, (family, degree), dim=shape[0])


def petsc_vec(u) -> Any:
    """The PETSc Vec that shares memory with a Function's dofs."""
    return u.x.petsc_vec if hasattr(u.x, "petsc_vec") else u.vector


def interpolation_points(V) -> np.ndarray:
    """Reference points at which V's element interpolates."""
    points = V.element.interpolation_points
    return points() if callable(points) else points


def bounding_box_tree(mesh, dim) -> Any:
    if hasattr(dolfinx.geometry, "bb_tree"):  # >= 0.7
        return dolfinx.geometry.bb_tree(mesh, dim)
    return dolfinx.geometry.BoundingBoxTree(mesh, dim)


def cell_candidates(tree, points) -> Any:
    """Cells whose bounding boxes hold each point (points: (n, 3) array)."""
    if hasattr(dolfinx.geometry, "compute_collisions_points"):  # >= 0.7
        return dolfinx.geometry.compute_collisions_points(tree, points)
    return dolfinx.geometry.compute_collisions(tree, points)


def cell_geometry_dofs(mesh) -> np.ndarray:
    """(num_cells_local + ghosts, nodes_per_cell) array of geometry node indices."""
    dofmap = mesh.geometry.dofmap
    if hasattr(dofmap, "array"):  # 0.5: AdjacencyList
        num_cells = len(dofmap.offsets) - 1
        return dofmap.array.reshape(num_cells, -1)
    return dofmap


def quiet_jit_logging() -> None:
    """dolfinx 0.5 compiles forms through distutils, which sets the root logger
    to INFO and prints every compiler call; keep only warnings and errors."""
    import logging

    root = logging.getLogger()
    if not any(getattr(f, "_halo_quiet", False) for f in root.filters):
        def keep(record) -> bool:
            return record.levelno >= logging.WARNING
        setattr(keep, "_halo_quiet", True)
        root.addFilter(keep)


def settle_coordinate_element(mesh) -> Any:
    """Give ``mesh`` the coordinate element FFCx would give it, now.

    FFCx 0.5 (dolfinx 0.5) replaces a mesh's coordinate element by its
    'equispaced' variant when it first compiles a form on that mesh (a JIT
    cache miss; ffcx/analysis.py), which changes the repr, and so the hash,
    of every UFL Argument on the mesh made afterwards: a form that combines a
    TestFunction made before such a compile with one made after fails with
    "Found different Arguments with same number and part". Which compile
    misses the cache depends on the cache and the rank, so demo_merge failed
    on 2 ranks from a cold cache. Settled at creation, nothing changes later.
    dolfinx 0.9's coordinate elements (basix) carry their variant: untouched."""
    import ufl

    legacy = getattr(ufl, "VectorElement", None)  # gone from UFL 2024 (dolfinx 0.9)
    domain = mesh.ufl_domain()
    element = domain.ufl_coordinate_element()
    sub = getattr(element, "_sub_element", None)
    if legacy is not None and isinstance(element, legacy) and sub is not None and sub.variant() is None:
        equispaced = ufl.FiniteElement(sub.family(), sub.cell(), sub.degree(), quad_scheme=sub.quadrature_scheme(),
                                       variant="equispaced")
        domain._ufl_coordinate_element = ufl.VectorElement(equispaced, dim=element.value_shape()[0])
    return mesh


def interval_mesh(comm, nodes) -> Any:
    """A mesh of the interval with the given sorted nodes (made on rank 0, distributed),
    its coordinate element settled."""
    import numpy as np

    nodes = np.asarray(nodes, dtype=np.float64)
    cells = np.column_stack([np.arange(len(nodes) - 1), np.arange(1, len(nodes))])
    return simplex_mesh(comm, nodes[:, None], cells, "interval")


def triangle_mesh(comm, x, cells) -> Any:
    """A mesh of the triangles ``cells`` (m, 3) on the nodes ``x`` (n, 2) given on rank 0
    (the other ranks' arrays are ignored), distributed, its coordinate element settled."""
    return simplex_mesh(comm, x, cells, "triangle")


def simplex_mesh(comm, x, cells, cell) -> Any:
    """The P1 mesh of ``cell`` ('interval', 'triangle') on rank 0's nodes ``x`` (n, gdim)
    and ``cells``, distributed (ghosts across shared facets), its coordinate element settled."""
    import numpy as np
    import ufl
    from dolfinx import mesh as dmesh

    x, cells = np.asarray(x, dtype=np.float64), np.asarray(cells, dtype=np.int64)
    if comm.rank != 0:
        x, cells = np.zeros((0, x.shape[1])), np.zeros((0, cells.shape[1]), dtype=np.int64)
    x, cells = np.ascontiguousarray(x), np.ascontiguousarray(cells)
    if hasattr(ufl, "VectorElement"):  # 0.5: legacy UFL elements
        element = ufl.VectorElement("Lagrange", getattr(ufl, cell), 1)
    else:
        import basix.ufl

        element = basix.ufl.element("Lagrange", cell, 1, shape=(x.shape[1],))
    return settle_coordinate_element(dmesh.create_mesh(comm, cells, x, ufl.Mesh(element), **_shared_facet(dmesh)))


def _shared_facet(dmesh):
    """create_mesh's arguments for ghost cells across shared facets. 0.5 does so by default;
    0.9 defaults to no ghosts, and in 1D then takes a vertex between two ranks for an end
    of the interval (its interprocess facets come out empty), so ds integrated over it."""
    import inspect

    if "ghost_mode" in inspect.signature(dmesh.create_mesh).parameters:  # 0.5
        return {}
    return {"partitioner": dmesh.create_cell_partitioner(dmesh.GhostMode.shared_facet)}


def refine_cells(mesh, cells) -> Any:
    """``mesh`` with the given (local) cells refined (Plaza: their edges split,
    neighbours closed conformingly), redistributed, its coordinate element settled."""
    import inspect

    from dolfinx import mesh as dmesh

    tdim = mesh.topology.dim
    mesh.topology.create_entities(1)
    mesh.topology.create_connectivity(tdim, 1)
    first = next(iter(inspect.signature(dmesh.compute_incident_entities).parameters))
    where = mesh.topology if first == "topology" else mesh  # 0.9 takes the topology, 0.5 the mesh
    edges = dmesh.compute_incident_entities(where, cells.astype("int32"), tdim, 1)
    refined = dmesh.refine(mesh, edges)
    return settle_coordinate_element(refined[0] if isinstance(refined, tuple) else refined)  # 0.9: a tuple


def gmsh_model_to_mesh(model, comm, rank, gdim) -> Any:
    """dolfinx mesh from a gmsh model built on ``rank``."""
    from dolfinx.io import gmshio

    result: Any = gmshio.model_to_mesh(model, comm, rank, gdim=gdim)
    return result[0] if isinstance(result, tuple) else result.mesh


def cell_dofs(V) -> np.ndarray:
    """(num_cells_local + ghosts, dofs_per_cell) array of V's cell dofs."""
    dofmap = V.dofmap.list
    if hasattr(dofmap, "array"):  # 0.5: AdjacencyList
        return dofmap.array.reshape(len(dofmap.offsets) - 1, -1)
    return dofmap


def mixed_space(mesh, parts) -> Any:
    """Mixed Lagrange space of ``parts``, a list of (degree, shape or None)."""
    if hasattr(fem, "functionspace"):  # >= 0.7: basix.ufl elements
        import basix.ufl

        cell = mesh.basix_cell()
        elements = [basix.ufl.element("Lagrange", cell, deg, shape=tuple(shape) if shape else None)
                    for deg, shape in parts]
        return fem.functionspace(mesh, basix.ufl.mixed_element(elements))
    import ufl

    cell = mesh.ufl_cell()
    elements = [ufl.FiniteElement("Lagrange", cell, deg) if not shape
                else ufl.VectorElement("Lagrange", cell, deg, dim=shape[0]) for deg, shape in parts]
    return fem.FunctionSpace(mesh, ufl.MixedElement(elements))


def apply_lifting(b, forms, bcs, x0, scale) -> None:
    """b -= scale A (x0 - g), dolfinx.fem.petsc.apply_lifting (its last argument
    is 'scale' in 0.5 and 'alpha' in 0.9; passed by position)."""
    import dolfinx.fem.petsc as fem_petsc

    fem_petsc.apply_lifting(b, forms, bcs, x0, scale)


def set_bc(b, bcs, x0, scale) -> None:
    """b[bc dofs] = scale (g - x0), dolfinx.fem.petsc.set_bc, likewise."""
    import dolfinx.fem.petsc as fem_petsc

    fem_petsc.set_bc(b, bcs, x0, scale)
