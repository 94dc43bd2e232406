"""The discrete model on one mesh: spaces, unknowns, boundary data and the state.

What is computed from the state lives beside it, each built on first use:
the lagged time step (:mod:`.timestep`), the named functionals and derived
fields (:mod:`.functionals`) and the coupled steady system on the mixed space
(:mod:`.steady`), so a run that never asks for one never compiles it.
"""

from typing import Any

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc

import dolfinx_halo.forms as forms
from ..compat import cell_geometry_dofs, function_space
from ..parameters import Constants, Parameters
from ..solvers import ELLIPTIC, LinearSolver, direct
from .boundary import velocity_bcs
from .functionals import Functionals
from .steady import SteadySystem
from .timestep import TimeStep


class Model:
    """Unknowns V (velocity), A (F-actin density), e (strain measure) on ``geometry``.

    cells    cells per unit length, 1 / h (Geometry.create_mesh)
    degree   Lagrange degree of A and e (default 1)
    vdegree  Lagrange degree of V (default: Geometry.velocity_degree)
    mesh     a mesh of the geometry to use instead of its own at ``cells`` (a
             locally refined one, dolfinx_halo.driver.refinement)
    levels   how many times that mesh was refined locally (0: the geometry's own)
    """

    def __init__(self, geometry, params, cells, degree=1, vdegree=None, comm=MPI.COMM_WORLD, mesh=None,
                 levels=0):
        self.geometry, self.cells, self.comm, self.levels = geometry, int(cells), comm, int(levels)
        self.params = Parameters(**params.as_dict())
        self.degree = int(degree)
        self.vdegree = int(vdegree) if vdegree is not None else geometry.velocity_degree(self.degree)
        self.mesh = mesh = geometry.create_mesh(comm, cells) if mesh is None else mesh
        tdim = mesh.topology.dim
        self.ops = geometry.operators(mesh, max(self.degree, self.vdegree))
        self.c = Constants(mesh, self.params)
        self.dt = fem.Constant(mesh, PETSc.ScalarType(1e-3))

        self.Q = function_space(mesh, self.degree)
        self.W = function_space(mesh, self.vdegree, geometry.velocity_shape(mesh))
        self.A, self.A_old = fem.Function(self.Q, name="A"), fem.Function(self.Q)
        self.e, self.e_old = fem.Function(self.Q, name="e"), fem.Function(self.Q)
        self.V = fem.Function(self.W, name="V")
        self.V_b = fem.Function(self.W)  # boundary velocity V0 * inward direction
        self.inward = fem.Function(self.W)  # the geometry's inward direction, interpolated once
        self.inward.interpolate(geometry.inward)
        self._steady = self._time_step = None  # built on first use
        self._companions = {}  # Models of this discretisation on other meshes of the geometry
        self.set_boundary_velocity()

        # Dirichlet data: V on the assembling boundary (and V = 0 where the geometry
        # pins it); A = 1 and e = e_b on the assembling boundary, which is all inflow.
        mesh.topology.create_connectivity(tdim - 1, tdim)
        self.outer_facets = geometry.assembling_facets(mesh)
        self.bcs_V = velocity_bcs(geometry, self.W, self.V_b, self.outer_facets)
        Q_dofs = fem.locate_dofs_topological(self.Q, tdim - 1, self.outer_facets)
        self.A_boundary = fem.Constant(mesh, PETSc.ScalarType(1.0))
        self.bcs_A = [fem.dirichletbc(self.A_boundary, Q_dofs, self.Q)]
        self.bcs_e = [fem.dirichletbc(self.c.e_b, Q_dofs, self.Q)]

        v, w = ufl.TrialFunction(self.W), ufl.TestFunction(self.W)
        a_V, L_V = forms.force_balance(self.ops, v, w, self.A, self.e, self.c)
        self.velocity = LinearSolver(a_V, L_V, self.bcs_V, self.V, "halo_V_", self.fixed_matrix_solver(),
                                     constant_matrix=True)
        self.functionals = Functionals(self)
        self.set_initial_state()

    def fixed_matrix_solver(self) -> dict[str, Any]:
        """Options of a solver whose matrix is fixed in time: factorised once, so
        that each step costs a pair of triangular solves (measured faster than
        CG + BoomerAMG up to the scenes' sizes: 50k P2 dofs in 3D, 0.19 s vs 1.6 s
        a solve); past 300k velocity dofs CG + BoomerAMG."""
        n = self.num_dofs["V"]
        return direct(self.comm, n, self.geometry.banded) if n < 300_000 else ELLIPTIC

    @property
    def time_step(self) -> TimeStep:
        """The lagged backward-Euler step (:class:`.timestep.TimeStep`), built on first use."""
        if self._time_step is None:
            self._time_step = TimeStep(self)
        return self._time_step

    def linear_iterations(self) -> float | None:
        """Mean KSP iterations per coupled linear solve so far (None: no coupled solve)."""
        return None if self._steady is None else self._steady.linear_iterations()

    def steady_system(self) -> SteadySystem:
        """The coupled steady problem (:class:`.steady.SteadySystem`), built on first use."""
        if self._steady is None:
            self._steady = SteadySystem(self)
        return self._steady

    def companion(self, geometry, cells=None) -> "Model":
        """A Model of this one's cells (or ``cells``), degrees and parameters on another
        mesh of its geometry (``geometry``: e.g. the uniform mesh growth rates are computed
        on), built on first use and kept: a sweep builds and compiles it once."""
        cells = self.cells if cells is None else cells
        key = (geometry.identity(), cells)
        if key not in self._companions:
            self._companions[key] = Model(geometry, self.params, cells, self.degree, self.vdegree, self.comm)
        other = self._companions[key]
        other.update_parameters(self.params)
        return other

    # -- state ----------------------------------------------------------------
    def set_boundary_velocity(self) -> None:
        """V_b = V0 times the geometry's inward direction (an update of V0 costs no
        interpolation: a Python callable's costs 2 ms on dolfinx 0.5, whose first try
        formats the cells array into a TypeError)."""
        self.V_b.x.array[:] = float(self.c.V0.value) * self.inward.x.array
        if self._steady is not None:
            self._steady.V_b.interpolate(self.V_b)

    def update_parameters(self, params) -> None:
        """Change parameter values (no recompilation): continuation starts here."""
        old = self.params
        self.params = Parameters(**params.as_dict())
        self.c.update(self.params)
        self.set_boundary_velocity()
        if (old.eta, old.eta_prime) != (self.params.eta, self.params.eta_prime):
            self.velocity.assemble_matrix()  # the only fixed matrix that depends on parameters

    def set_initial_state(self, A0=1.0, e0=None) -> None:
        """Uniform initial state: the boundary density and strain everywhere."""
        e0 = self.params.e_b if e0 is None else e0
        for u, value in ((self.A, A0), (self.e, e0)):
            u.x.array[:] = value
        self.commit()
        self.velocity.solve()

    def snapshot(self) -> list[np.ndarray]:
        """Copies of the state (A, e, V), for :meth:`restore`."""
        return [u.x.array.copy() for u in (self.A, self.e, self.V)]

    def restore(self, snapshot) -> None:
        """Go back to a :meth:`snapshot` (and make it the old state too)."""
        for u, values in zip((self.A, self.e, self.V), snapshot):
            u.x.array[:] = values
        self.commit()

    def commit(self) -> None:
        """Make the current A and e the old state of the next time step."""
        self.A_old.x.array[:] = self.A.x.array
        self.e_old.x.array[:] = self.e.x.array

    def solve_velocity(self) -> Any:
        """V from the force balance at the current A and e."""
        self.velocity.solve()
        return self.V

    def state(self) -> dict[str, Any]:
        """{A, e, V} of the state (V in the space of A): what a profile samples."""
        return {"A": self.A, "e": self.e, "V": self.velocity_in_Q()}

    def velocity_in_Q(self) -> Any:
        """V in the space of A (radial V, a scalar: so that profiles share A's
        dofs); on meshes V itself."""
        if self.V.ufl_shape != ():
            return self.V
        V = fem.Function(self.Q, name="V")
        V.interpolate(self.V)
        return V

    # -- sizes ------------------------------------------------------------------
    @property
    def num_dofs(self) -> dict[str, int]:
        def n(V) -> int:
            return V.dofmap.index_map.size_global * V.dofmap.index_map_bs
        return {"A": n(self.Q), "e": n(self.Q), "V": n(self.W)}

    def h_min(self) -> float:
        """Smallest cell diameter (longest vertex distance of a simplex) over all
        ranks; the mesh does not move, so it is computed once."""
        if not hasattr(self, "_h_min"):
            n = self.mesh.topology.index_map(self.mesh.topology.dim).size_local
            x = self.mesh.geometry.x[cell_geometry_dofs(self.mesh)[:n]]
            diam = np.max(np.linalg.norm(x[:, :, None, :] - x[:, None, :, :], axis=-1), axis=(1, 2))
            self._h_min = self.comm.allreduce(float(np.min(diam)) if n else np.inf, op=MPI.MIN)
        return self._h_min

    def h_boundary(self) -> float:
        """Cell size at the assembling boundary: the geometry's at ``cells``; on a locally
        refined mesh the largest of its boundary cells' shortest edges (on the geometry's own
        mesh that is 1 / cells too)."""
        if not self.levels:
            return self.geometry.h_boundary(self.cells)
        if not hasattr(self, "_h_boundary"):
            cells = self.boundary_cells()
            x = self.mesh.geometry.x[cell_geometry_dofs(self.mesh)[cells]]
            edges = np.linalg.norm(x[:, :, None, :] - x[:, None, :, :], axis=-1)
            shortest = np.min(np.where(edges > 0, edges, np.inf), axis=(1, 2))
            self._h_boundary = self.comm.allreduce(float(np.max(shortest)) if cells.size else 0.0, op=MPI.MAX)
        return self._h_boundary

    def boundary_cells(self) -> np.ndarray:
        """The owned cells with a facet on the assembling boundary."""
        tdim = self.mesh.topology.dim
        self.mesh.topology.create_connectivity(tdim - 1, tdim)
        to_cells = self.mesh.topology.connectivity(tdim - 1, tdim)
        n = self.mesh.topology.index_map(tdim).size_local
        cells = [c for f in self.outer_facets for c in to_cells.links(f) if c < n]
        return np.unique(np.asarray(cells, dtype=np.int64))

    def max_speed(self) -> float:
        v = self.V.x.array.reshape(-1, self.W.dofmap.index_map_bs)
        local = float(np.max(np.linalg.norm(v, axis=1))) if v.size else 0.0
        return self.comm.allreduce(local, op=MPI.MAX)
