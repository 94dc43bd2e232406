"""What every droplet shape provides. A geometry is one class: how its domain is
meshed and refined, which operators and measure the forms use on it, which
boundary assembles actin and which way the boundary velocity points, how a
profile along a radius is sampled, how a state moves to a finer mesh, and the
closed-form facts the independent judge checks. Nothing outside this package
asks what kind of geometry a run has."""

from typing import Any, Callable

import numpy as np
import ufl
from dolfinx import mesh as dmesh

from ..evaluation import transfer_p1
from dolfinx_halo.forms import Cartesian
from .output import Output


class Geometry(Output):
    """A droplet shape on a 2D or 3D mesh (the base behaviour); the radial
    reductions override what differs. Subclasses give ``name``, ``dim``,
    ``description`` and :meth:`create_mesh`."""

    name = ""
    dim = 2  # dimension of the physical droplet

    @property
    def mesh_dim(self) -> int:
        """Dimension of the mesh (the physical one but for an axisymmetric meridian)."""
        return self.dim
    description = ""
    #: the fields live on the interval [0, 1] in the distance R from the centre
    #: (written to summary.json and checkpoints; never branched on outside this package)
    radial = False
    #: systems are banded (1D): a direct factorisation is cheap at any size (dolfinx_halo.solvers.direct)
    banded = False
    #: the name of the coordinate a ParaView index adds as a field (radial: 'R'), or None
    coordinate_field: str | None = None
    #: demo_merge in this droplet, where it is a round one: the exact reduction the merge is computed
    #: on, its family's coarsest cells (and with --quick), rtol and, where its own, the time bar's rtol
    #: factor (None: the square's scene; what was measured: studies/merge/droplets.py)
    merge_family: dict | None = None

    def identity(self) -> tuple[Any, ...]:
        """What makes two geometries the same (a checkpoint must match it)."""
        return (type(self).__name__, self.name)

    def family(self) -> tuple[Any, ...]:
        """The identity without what a case's parameters set (a radial mesh's layer
        grading): a given Model serves every case of its family (a sweep's points)."""
        return self.identity()

    def __eq__(self, other):
        return isinstance(other, Geometry) and self.identity() == other.identity()

    def __hash__(self):
        return hash(self.identity())

    def __repr__(self):
        return f"{type(self).__name__}{self.identity()[1:]}"

    # -- the domain ------------------------------------------------------------
    def create_mesh(self, comm, cells) -> Any:
        """Mesh with ``cells`` cells per unit length: ``cells`` is 1 / h everywhere in
        this package (the unit radius of a droplet, the unit side of a box; a graded
        radial mesh's largest cell is 1 / cells)."""
        raise NotImplementedError

    @property
    def centre_point(self) -> np.ndarray:
        """The centre of the droplet (3 coordinates)."""
        return np.zeros(3)

    def radius(self) -> float:
        """Length of the ray from the centre to the boundary along +x."""
        return 1.0

    def distance_from_centre(self, x) -> np.ndarray:
        """|x - centre| of points x (shape (n, 3))."""
        return np.linalg.norm(np.asarray(x) - self.centre_point[None, :], axis=1)

    def distance_expression(self, ops) -> Any:
        """|x - centre| as a UFL expression on the mesh of ``ops``."""
        d = ops.x - ufl.as_vector(self.centre_point[: ops.x.ufl_shape[0]].tolist())
        return ufl.sqrt(ufl.dot(d, d))

    def volume_weight(self, x) -> np.ndarray:
        """The weight of the volume element at points x (n, 3) of the mesh: 1 on a mesh."""
        return np.ones(len(x))

    def with_extent(self, extent) -> "Geometry":
        """This geometry with another extent (box geometries only)."""
        raise ValueError(f"extent applies to box geometries, not {self.name}")

    #: the kind of mesh ('uniform'; radial geometries also have 'graded')
    mesh_kind = "uniform"

    def meshed(self, mesh_kind) -> "Geometry":
        """This geometry on another kind of mesh."""
        if mesh_kind != "uniform":
            raise ValueError(f"{self.name} has only the uniform mesh, not {mesh_kind!r}")
        return self

    def resolving_layer(self, params) -> "Geometry":
        """This geometry with a mesh graded toward the assembling boundary for the
        layer of ``params``, where it has such a mesh (the radial graded one)."""
        return self

    #: the inner end of a mesh that leaves out the centre (None: it reaches it)
    inner_end = None

    def core_radius(self, cells, core_cells) -> float:
        """The radius of the centre core checks leave out: ``core_cells`` cells (a singular
        centre over- and undershoots over a fixed number of cells of a uniform mesh)."""
        return core_cells / cells

    def h_boundary(self, cells) -> float:
        """Cell size at the assembling boundary (the meshes are uniform)."""
        return 1.0 / cells

    # -- the forms ----------------------------------------------------------------
    def operators(self, mesh, degree) -> Any:
        """The forms' operators (grad, div, volume element) on ``mesh``, with a
        quadrature exact for products of degree ``degree`` fields."""
        return Cartesian(mesh, quadrature_degree=2 * degree + 1)

    def velocity_degree(self, degree) -> int:
        """The Lagrange degree of V when a case does not say: degree + 1, so that div V, which
        drives compression in the transport equations, lies in the space of A and e."""
        return degree + 1

    def velocity_shape(self, mesh) -> tuple[int] | None:
        """Value shape of V: a vector of the mesh's dimension."""
        return (mesh.geometry.dim,)

    def pinned_velocity(self) -> Callable[[np.ndarray], np.ndarray] | None:
        """Marker of the points where V = 0 besides the boundary data, or None."""
        return None

    def symmetry_conditions(self) -> tuple[tuple[int, Callable[[np.ndarray], np.ndarray]], ...]:
        """((component i, marker), ...): V_i = 0 on the boundary the marker finds
        (a mirror line of a reduced domain); none by default."""
        return ()

    def assembling_boundary(self, x) -> np.ndarray:
        """Marker of the boundary where actin assembles (V = V0 inward, A = 1,
        e = e_b): the whole boundary."""
        return np.full(x.shape[1], True)

    def assembling_facets(self, mesh) -> np.ndarray:
        """The (local) boundary facets where actin assembles: those whose vertices the
        marker finds, less those on a mirror line (a facet of a refined curved boundary
        need not lie on the curve, so a sector's arc is what its mirror lines leave)."""
        fdim = mesh.topology.dim - 1
        facets = dmesh.locate_entities_boundary(mesh, fdim, self.assembling_boundary)
        for _, marker in self.symmetry_conditions():
            facets = np.setdiff1d(facets, dmesh.locate_entities_boundary(mesh, fdim, marker))
        return facets.astype(np.int32)

    def inward(self, x) -> np.ndarray:
        """Unit direction of the boundary velocity at points x (shape (3, n)):
        towards the centre (the supplement's Eq. 33 read as 'radially inward';
        -n on a sphere)."""
        d = self.centre_point[: self.mesh_dim, None] - x[: self.mesh_dim]
        norm = np.linalg.norm(d, axis=0)
        return d / np.where(norm > 0, norm, 1.0)

    def exact_density(self, params, r) -> np.ndarray | None:
        """The exact steady A at distances r from the centre where there is one (the
        inelastic network, alpha = M = 0, in a unit ball: dolfinx_halo.exact), else None."""
        return None

    def mean_influx(self, V0) -> float:
        """(1/|Omega|) int -V_b.n over the boundary, for |V_b| = V0: the exact
        supply of a unit boundary density per volume (the steady balances)."""
        raise NotImplementedError

    # -- resolution -----------------------------------------------------------------
    def family_mesh(self, comm, cells, doublings) -> Any:
        """The mesh of a family of resolutions (cells * 2^doublings) whose error falls
        smoothly, for an extrapolation: create_mesh's (structured meshes nest)."""
        return self.create_mesh(comm, cells * 2 ** doublings)

    def transfer(self, source, target) -> bool:
        """Start the Model ``target`` (another mesh of this geometry) from the
        state of ``source``: A and e interpolated (P1 on triangles; the caller
        solves for V); returns False when it is not moved (tetrahedra: the
        target keeps its uniform initial state)."""
        if not (self.moves_states(source) and self.moves_states(target)):
            return False
        transfer_p1(source.A, target.A)
        transfer_p1(source.e, target.e)
        target.commit()
        return True

    def moves_states(self, model) -> bool:
        """Whether :meth:`transfer` moves a state from or to ``model`` (P1 on triangles)."""
        return model.mesh.topology.dim == 2 and model.degree == 1

    # -- demo_merge's two halos ---------------------------------------------------------
    def two_halos(self) -> dict[str, Any] | None:
        """How demo_merge lays out its two halos in this droplet: {'geometry', 'extent'}
        of the small droplet whose steady halo is copied, 'centres' (two points, 3
        coordinates) its copies' centres go to, and 'cells' of the small state (None:
        the merge's own, on the same grid). None: the geometry has no such layout."""
        return None

    def holds(self, x) -> np.ndarray:
        """Whether the points x (n, 3) lie in the (closed) droplet."""
        raise NotImplementedError

    def field_reader(self, data, name) -> Callable[[np.ndarray], np.ndarray]:
        """points (n, 3) -> the field ``name`` of a checkpoint of this geometry (the
        io.checkpoint.read_fields ``data``)."""
        raise NotImplementedError

    def estimated_unknowns(self, cells, degree, vdegree) -> float:
        """An upper estimate of the unknowns (V, A, e), for the memory check."""
        span = 2.0 * cells  # cells across a domain of diameter at most 2
        n = self.mesh_dim
        return n * (vdegree * span) ** n + 2 * (degree * span) ** n

    def max_ranks(self, cells) -> int | None:
        """The most MPI ranks a mesh of ``cells`` can be shared by, or None (no limit)."""
        return None
