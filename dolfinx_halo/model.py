"""The discrete model on one mesh: spaces, unknowns, boundary data, compiled
forms and their solvers. One time step is :meth:`Model.advance`:

1. force balance for V from the current A and e (matrix fixed in time),
2. backward-Euler SUPG steps of A and e with that V.

The coupled steady equations F(V, A, e) = 0 of :mod:`dolfinx_halo.forms.steady`
live on a mixed space built on first use (:meth:`Model.steady_system`), so a
run that never asks for Newton never compiles them.
"""

import numpy as np
import ufl
from dolfinx import fem
from dolfinx import mesh as dmesh
from mpi4py import MPI
from petsc4py import PETSc

from . import forms
from .compat import cell_geometry_dofs, function_space, interpolation_points, mixed_space
from .parameters import Constants, Parameters
from .solvers import ELLIPTIC, TRANSPORT, LinearSolver, SolverError, direct


class Model:
    """Unknowns V (velocity), A (F-actin density), e (strain measure) on ``geometry``.

    degree   Lagrange degree of A and e (default 1)
    vdegree  Lagrange degree of V (default degree + 1, so that div V, which drives
             compression in the transport equations, lies in the space of A and e)
    """

    def __init__(self, geometry, params, cells, degree=1, vdegree=None, comm=MPI.COMM_WORLD):
        self.geometry, self.cells, self.comm = geometry, int(cells), comm
        self.params = Parameters(**params.as_dict()).validate()
        self.degree = int(degree)
        self.vdegree = int(vdegree) if vdegree is not None else self.degree + 1
        self.mesh = mesh = geometry.create_mesh(comm, cells)
        tdim = mesh.topology.dim
        self.ops = geometry.operators(mesh, max(self.degree, self.vdegree))
        vshape = geometry.velocity_shape(mesh)
        self.c = Constants(mesh, self.params)
        self.dt = fem.Constant(mesh, PETSc.ScalarType(1e-3))

        self.Q = function_space(mesh, self.degree)
        self.W = function_space(mesh, self.vdegree, vshape)
        self.A, self.A_old = fem.Function(self.Q, name="A"), fem.Function(self.Q)
        self.e, self.e_old = fem.Function(self.Q, name="e"), fem.Function(self.Q)
        self.V = fem.Function(self.W, name="V")
        self.V_b = fem.Function(self.W)  # boundary velocity V0 * inward direction
        self._steady = None  # the coupled steady system, built on first use
        self.set_boundary_velocity()

        # Dirichlet data: V on the assembling boundary (and V = 0 where the geometry
        # pins it); A = 1 and e = e_b on the assembling boundary, which is all inflow.
        mesh.topology.create_connectivity(tdim - 1, tdim)
        outer_facets = _locate_facets(mesh, geometry.assembling_boundary)
        self.bcs_V = velocity_bcs(geometry, self.W, self.V_b, outer_facets)
        Q_dofs = fem.locate_dofs_topological(self.Q, tdim - 1, outer_facets)
        self.A_boundary = fem.Constant(mesh, PETSc.ScalarType(1.0))
        self.bcs_A = [fem.dirichletbc(self.A_boundary, Q_dofs, self.Q)]
        self.bcs_e = [fem.dirichletbc(self.c.e_b, Q_dofs, self.Q)]

        self._build_solvers()
        self._build_functionals()
        self.volume = self.integrate("volume")  # fixed: not re-assembled every step
        self.set_initial_state()

    # -- set-up ---------------------------------------------------------------
    def _build_solvers(self):
        ops, c = self.ops, self.c
        v, w = ufl.TrialFunction(self.W), ufl.TestFunction(self.W)
        a_V, L_V = forms.force_balance(ops, v, w, self.A, self.e, c)
        self.velocity = LinearSolver(a_V, L_V, self.bcs_V, self.V, "halo_V_",
                                     self._elliptic_defaults(), constant_matrix=True)
        self._transport = None  # the time step's A and e solvers, built on first use

    @property
    def density(self):
        """Solver of the backward-Euler SUPG step of A (built on first use: a
        Newton run never steps in time)."""
        if self._transport is None:
            self._transport = self._build_transport()
        return self._transport[0]

    @property
    def strain(self):
        """Solver of the backward-Euler SUPG step of e (built with :attr:`density`)."""
        self.density
        return self._transport[1]

    def _build_transport(self):
        ops, c = self.ops, self.c
        u, q = ufl.TrialFunction(self.Q), ufl.TestFunction(self.Q)
        # the stress-compression feedback on A at the old state, on e with the new A
        dA, _ = forms.compression_response(self.A_old, self.e_old, c)
        _, de = forms.compression_response(self.A, self.e_old, c)
        a_A, L_A = forms.advection_reaction(ops, u, q, self.A_old, self.V, self.dt, c.B, c.Gamma,
                                            feedback=-dA)
        # 1D (radial) systems are small and banded: direct; on meshes, GMRES + ILU
        transport = direct(self.comm, self.num_dofs["A"], True) if self.mesh.topology.dim == 1 else TRANSPORT
        density = LinearSolver(a_A, L_A, self.bcs_A, self.A, "halo_A_", transport)
        s, k = forms.strain_relaxation(self.e_old, c.q)
        a_e, L_e = forms.advection_reaction(ops, u, q, self.e_old, self.V, self.dt, s, k, feedback=-de)
        return density, LinearSolver(a_e, L_e, self.bcs_e, self.e, "halo_e_", transport)

    def _elliptic_defaults(self):
        """Matrices fixed in time are factorised once, so that each step costs
        a pair of triangular solves: measured faster than CG + BoomerAMG up to
        the sizes of the scenes (50k P2 dofs in 3D: 0.19 s vs 1.6 s a solve).
        Small systems on one process use PETSc's own LU (see solvers.direct),
        others MUMPS; past 300k velocity dofs, CG + BoomerAMG."""
        n = self.num_dofs["V"]
        return direct(self.comm, n, self.mesh.topology.dim == 1) if n < 300_000 else ELLIPTIC

    def _build_functionals(self):
        """The named functionals (UFL), each compiled on its first :meth:`integrate`
        (a Newton run never asks for the rates)."""
        ops = self.ops
        self._functionals = {
            "volume": forms.integral(ops, fem.Constant(self.mesh, PETSc.ScalarType(1.0))),
            "mass": forms.integral(ops, self.A),
            "strain_integral": forms.integral(ops, self.e),
            "rate_A": forms.rate_l1(ops, self.A, self.A_old, self.dt),
            "rate_e": forms.rate_l1(ops, self.e, self.e_old, self.dt),
            "influx_A": forms.boundary_influx(ops, self.V, self.A_boundary),
            "influx_e": forms.boundary_influx(ops, self.V, self.c.e_b),
            # the relaxation law k(e)(1 - e) integrated (dolfinx_halo.checks: the strain balance)
            "relaxation": forms.integral(ops, forms.strain_relaxation(self.e, self.c.q)[0] * (1.0 - self.e)),
        }
        self._forms = {}

    def node_weights(self):
        """int phi_i over the domain for the dofs of A's space (the lumped mass), cached."""
        if not hasattr(self, "_node_weights"):
            self._node_weights = lumped_weights(self.ops, self.Q)
        return self._node_weights

    def integrate(self, name):
        """Value of a named compiled functional, summed over ranks."""
        if name not in self._forms:  # collective, as integrate is
            self._forms[name] = fem.form(self._functionals[name])
        return self.comm.allreduce(fem.assemble_scalar(self._forms[name]), op=MPI.SUM)

    # -- state ----------------------------------------------------------------
    def set_boundary_velocity(self):
        """V_b = V0 times the geometry's inward direction."""
        V0 = float(self.c.V0.value)
        self.V_b.interpolate(lambda x: V0 * self.geometry.inward(x))
        if self._steady is not None:
            self._steady.V_b.interpolate(self.V_b)

    def update_parameters(self, params):
        """Change parameter values (no recompilation): continuation starts here."""
        old = self.params
        self.params = Parameters(**params.as_dict()).validate()
        self.c.update(self.params)
        self.set_boundary_velocity()
        if (old.eta, old.eta_prime) != (self.params.eta, self.params.eta_prime):
            self.velocity.assemble_matrix()  # the only fixed matrix that depends on parameters

    def set_initial_state(self, A0=1.0, e0=None):
        """Uniform initial state: the boundary density and strain everywhere."""
        e0 = self.params.e_b if e0 is None else e0
        for u, value in ((self.A, A0), (self.e, e0)):
            u.x.array[:] = value
        self.commit()
        self.velocity.solve()

    def snapshot(self):
        """Copies of the state (A, e, V), for :meth:`restore`."""
        return [u.x.array.copy() for u in (self.A, self.e, self.V)]

    def restore(self, snapshot):
        """Go back to a :meth:`snapshot` (and make it the old state too)."""
        for u, values in zip((self.A, self.e, self.V), snapshot):
            u.x.array[:] = values
        self.commit()

    def commit(self):
        """Make the current A and e the old state of the next time step."""
        self.A_old.x.array[:] = self.A.x.array
        self.e_old.x.array[:] = self.e.x.array

    def solve_velocity(self):
        """V from the force balance at the current A and e."""
        self.velocity.solve()
        return self.V

    def velocity_in_Q(self):
        """V in the space of A (radial V, a scalar: so that profiles share A's
        dofs); on meshes V itself."""
        if self.V.ufl_shape != ():
            return self.V
        V = fem.Function(self.Q, name="V")
        V.interpolate(self.V)
        return V

    def steady_system(self):
        """The coupled steady problem (built on first use): see SteadySystem."""
        if self._steady is None:
            self._steady = SteadySystem(self)
        return self._steady

    @property
    def num_dofs(self):
        def n(V):
            im = V.dofmap.index_map
            return im.size_global * V.dofmap.index_map_bs
        return {"A": n(self.Q), "e": n(self.Q), "V": n(self.W)}

    def h_min(self):
        """Smallest cell diameter (longest vertex distance of a simplex) over all
        ranks; the mesh does not move, so it is computed once."""
        if not hasattr(self, "_h_min"):
            self._h_min = self._smallest_diameter()
        return self._h_min

    def _smallest_diameter(self):
        n = self.mesh.topology.index_map(self.mesh.topology.dim).size_local
        x = self.mesh.geometry.x[cell_geometry_dofs(self.mesh)[:n]]
        diam = np.max(np.linalg.norm(x[:, :, None, :] - x[:, None, :, :], axis=-1), axis=(1, 2))
        local = float(np.min(diam)) if n else np.inf
        return self.comm.allreduce(local, op=MPI.MIN)

    def h_boundary(self):
        """Cell size at the assembling boundary: the meshes are uniform, with
        ``cells`` cells across the unit length."""
        return 1.0 / self.cells

    def max_speed(self):
        v = self.V.x.array.reshape(-1, self.W.dofmap.index_map_bs)
        local = float(np.max(np.linalg.norm(v, axis=1))) if v.size else 0.0
        return self.comm.allreduce(local, op=MPI.MAX)

    # -- one time step ----------------------------------------------------------
    def advance(self, dt):
        """One step of length dt; returns the L1 rates (|dA/dT|, |de/dT|) relative
        to the volume, i.e. the mean absolute rate of change."""
        self.dt.value = dt
        self.velocity.solve()
        self.density.solve()
        self.strain.solve()
        for u in (self.V, self.A, self.e):  # collectively: every rank raises, or none
            if not self.comm.allreduce(bool(np.all(np.isfinite(u.x.array))), op=MPI.LAND):
                raise SolverError(f"non-finite values in {u.name} after a step of dt = {dt:g}")
        rates = self.integrate("rate_A") / self.volume, self.integrate("rate_e") / self.volume
        self.commit()
        return rates

    def stress_fields(self):
        """The radial-balance stresses as Functions in the space of A:
        viscous (2 eta + eta') div V (L2 projection, with the volume element),
        elastic alpha A_+^nu (1 - e) and myosin M A (nodal interpolation), total."""
        if not hasattr(self, "_stress"):
            ops, c = self.ops, self.c
            self._stress = {k: fem.Function(self.Q, name=k) for k in
                            ("sigma_viscous", "sigma_elastic", "sigma_myosin", "sigma_total")}
            u, q = ufl.TrialFunction(self.Q), ufl.TestFunction(self.Q)
            viscous = forms.effective_viscous_stress(ops, self.V, c.eta, c.eta_prime)
            self._projector = LinearSolver(u * q * ops.J * ops.dx, viscous * q * ops.J * ops.dx, [],
                                           self._stress["sigma_viscous"], "halo_proj_",
                                           self._elliptic_defaults(), constant_matrix=True)
            points = interpolation_points(self.Q)
            self._stress_expr = {
                "sigma_elastic": fem.Expression(forms.elastic_stress(self.A, self.e, c.alpha, c.nu), points),
                "sigma_myosin": fem.Expression(forms.myosin_stress(self.A, c.M), points),
            }
        self._projector.solve()
        for name, expr in self._stress_expr.items():
            self._stress[name].interpolate(expr)
        total = self._stress["sigma_total"]
        total.x.array[:] = sum(self._stress[k].x.array for k in
                               ("sigma_viscous", "sigma_elastic", "sigma_myosin"))
        return dict(self._stress)

    def diagnostics(self):
        vol = self.volume
        mass = self.integrate("mass")
        return {
            "volume": vol,
            "mass": mass,
            "mean_A": mass / vol,
            "mean_e": self.integrate("strain_integral") / vol,
            "influx_A": self.integrate("influx_A"),
            "influx_e": self.integrate("influx_e"),
        }


class SteadySystem:
    """F(w) = 0 for w = (V, A, e) on the mixed space of the model's spaces, with
    the model's boundary data, solved by :class:`~dolfinx_halo.solvers.newton.NewtonSolver`.
    ``load()`` copies the model's state into w, ``store()`` back (V, A, e and
    the old state), so every other part of the code sees one state."""

    def __init__(self, model):
        from .forms.steady import mass, steady_residual
        from .solvers.newton import NewtonSolver

        self.model = model
        mesh, g = model.mesh, model.geometry
        tdim = mesh.topology.dim
        vshape = g.velocity_shape(mesh)
        self.Z = Z = mixed_space(mesh, [(model.vdegree, vshape), (model.degree, None), (model.degree, None)])
        self.w = fem.Function(Z)
        V, A, e = ufl.split(self.w)
        self.tests = v, q, p = ufl.TestFunctions(Z)  # every form of this system tests with these
        F = steady_residual(model.ops, V, A, e, v, q, p, model.c)
        self.mass = lambda u: mass(model.ops, ufl.split(u)[1], ufl.split(u)[2], q, p)
        Z0, _ = Z.sub(0).collapse()
        self.V_b = fem.Function(Z0)
        self.V_b.interpolate(model.V_b)
        outer = _locate_facets(mesh, g.assembling_boundary)
        self.bcs = velocity_bcs(g, Z.sub(0), self.V_b, outer, collapsed=Z0)
        for i, value in ((1, model.A_boundary), (2, model.c.e_b)):
            self.bcs.append(fem.dirichletbc(value, fem.locate_dofs_topological(Z.sub(i), tdim - 1, outer),
                                            Z.sub(i)))
        self.solver = NewtonSolver(F, self.w, self.bcs, self.mass)
        self._F, self._stepper = F, None
        self.reference = {}  # |F| of the uniform state, per parameter set (dolfinx_halo.steady)
        # (model function, function on the collapsed subspace, its dofs in w)
        self._parts = []
        for i, u in enumerate((model.V, model.A, model.e)):
            Zi, dofs = Z.sub(i).collapse()
            self._parts.append((u, fem.Function(Zi), dofs))

    def stepper(self):
        """The solver of F(w) + shift time_derivative(w - w_prev) = 0 (options
        prefix ``halo_ts_``; dolfinx_halo.bdf uses its chord iterations and its
        KSP only), built on first use."""
        if self._stepper is None:
            from .forms.steady import time_derivative
            from .solvers.newton import NewtonSolver

            model = self.model

            def inertia(w, w_prev):
                V, A, e = ufl.split(w)
                _, A0, e0 = ufl.split(w_prev)
                _, q, p = self.tests
                return time_derivative(model.ops, A - A0, e - e0, V, e, q, p, model.c)

            self._stepper = NewtonSolver(self._F, self.w, self.bcs, self.mass, prefix="halo_ts_",
                                         inertia=inertia)
        return self._stepper

    def load(self):
        """w <- (V, A, e) of the model."""
        for u, part, dofs in self._parts:
            part.interpolate(u)
            self.w.x.array[dofs] = part.x.array
        self.w.x.scatter_forward()

    def store(self):
        """(V, A, e) of the model <- w, and the old state too."""
        for u, part, dofs in self._parts:
            part.x.array[:] = self.w.x.array[dofs]
            u.interpolate(part)
            u.x.scatter_forward()
        self.model.commit()

    def mass_matrix(self):
        """M of m(w, z) = int (A q + e p), zero on the Dirichlet rows."""
        import dolfinx.fem.petsc as fem_petsc

        if not hasattr(self, "_M"):
            form = fem.form(ufl.derivative(self.mass(self.w), self.w))
            self._M = fem_petsc.assemble_matrix(form, bcs=self.bcs, diagonal=0.0)
            self._M.assemble()
        return self._M


def lumped_weights(ops, space):
    """int phi_i over the domain (the volume element included) for the owned
    dofs of a scalar ``space``: the lumped mass, the weights of volume L1 norms."""
    import dolfinx.fem.petsc as fem_petsc

    b = fem_petsc.assemble_vector(fem.form(forms.integral(ops, ufl.TestFunction(space))))
    b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
    weights = b.getArray().copy()
    b.destroy()
    return weights


def velocity_bcs(geometry, space, V_b, outer_facets, collapsed=None):
    """V = V_b on the assembling boundary and V = 0 where the geometry pins it
    (``space`` may be a subspace of a mixed space, ``collapsed`` its collapse)."""
    mesh = space.mesh
    fdim = mesh.topology.dim - 1
    where = (space, collapsed) if collapsed is not None else space
    bcs = [fem.dirichletbc(V_b, fem.locate_dofs_topological(where, fdim, outer_facets),
                           *((space,) if collapsed is not None else ()))]
    pinned = geometry.pinned_velocity()
    if pinned is not None:
        dofs = fem.locate_dofs_topological(space, fdim, _locate_facets(mesh, pinned))
        bcs.append(fem.dirichletbc(PETSc.ScalarType(0.0), dofs, space))
    return bcs


def _locate_facets(mesh, marker):
    return dmesh.locate_entities_boundary(mesh, mesh.topology.dim - 1, marker)
