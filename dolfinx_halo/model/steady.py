"""The coupled steady equations F(w) = 0 for w = (V, A, e) on the mixed space of
a model's spaces (:mod:`dolfinx_halo.forms.steady`), with the model's boundary
data: the system Newton, the BDF2 steps and the stability analysis solve."""

from typing import Any

import ufl
from dolfinx import fem

from ..compat import mixed_space
from dolfinx_halo.forms.steady import mass, steady_residual, time_derivative
from ..solvers.newton import NewtonSolver
from .boundary import velocity_bcs


class SteadySystem:
    """F(w) = 0 on the mixed space, solved by :class:`~dolfinx_halo.solvers.newton.NewtonSolver`.
    ``load()`` copies the model's state into w, ``store()`` back (V, A, e and
    the old state), so every other part of the code sees one state."""

    def __init__(self, model):
        self.model = model
        mesh, g = model.mesh, model.geometry
        tdim = mesh.topology.dim
        self.Z = Z = mixed_space(mesh, [(model.vdegree, g.velocity_shape(mesh)), (model.degree, None),
                                        (model.degree, None)])
        self.w = fem.Function(Z)
        V, A, e = ufl.split(self.w)
        self.tests = v, q, p = ufl.TestFunctions(Z)  # every form of this system tests with these
        self._F = steady_residual(model.ops, V, A, e, v, q, p, model.c)
        self.mass = lambda u: mass(model.ops, ufl.split(u)[1], ufl.split(u)[2], q, p)
        Z0, _ = Z.sub(0).collapse()
        self.V_b = fem.Function(Z0)
        self.V_b.interpolate(model.V_b)
        self.bcs = velocity_bcs(g, Z.sub(0), self.V_b, model.outer_facets, collapsed=Z0)
        for i, value in ((1, model.A_boundary), (2, model.c.e_b)):
            dofs = fem.locate_dofs_topological(Z.sub(i), tdim - 1, model.outer_facets)
            self.bcs.append(fem.dirichletbc(value, dofs, Z.sub(i)))
        self.solver = NewtonSolver(self._F, self.w, self.bcs, self.mass, banded=g.banded)
        self._time_step_solver = None
        self._reference = {}  # |F| of the uniform state, for one parameter set
        # (model function, function on the collapsed subspace, its dofs in w)
        self._parts = []
        for i, u in enumerate((model.V, model.A, model.e)):
            Zi, dofs = Z.sub(i).collapse()
            self._parts.append((u, fem.Function(Zi), dofs))

    def time_step_solver(self) -> NewtonSolver:
        """The solver of F(w) + shift time_derivative(w - w_prev) = 0 (options
        prefix ``halo_ts_``; the BDF2 strategy uses its chord iterations and its
        KSP only), built on first use."""
        if self._time_step_solver is None:
            model = self.model

            def inertia(w, w_prev) -> Any:
                V, A, e = ufl.split(w)
                _, A0, e0 = ufl.split(w_prev)
                _, q, p = self.tests
                return time_derivative(model.ops, A - A0, e - e0, V, e, q, p, model.c)

            self._time_step_solver = NewtonSolver(self._F, self.w, self.bcs, self.mass, prefix="halo_ts_",
                                                  inertia=inertia, banded=model.geometry.banded)
        return self._time_step_solver

    def linear_iterations(self) -> float | None:
        """Mean KSP iterations per coupled linear solve (Newton, PTC, the BDF2 steps' chord
        iterations), None before any."""
        solvers = [s for s in (self.solver, self._time_step_solver) if s is not None]
        solves = sum(s.linear_solves for s in solvers)
        return sum(s.linear_iterations for s in solvers) / solves if solves else None

    def reference_norm(self) -> float:
        """|F| at the uniform initial state of the current parameters, the scale
        of relative residuals (computed once per parameter set: continuation
        calls Newton many times at one); the model's state is left as it was."""
        model = self.model
        key = tuple(model.params.as_dict().values())
        if self._reference.get("key") != key:
            saved = model.snapshot()
            model.set_initial_state()
            self.load()
            self._reference = {"key": key, "norm": self.solver.residual_norm()}
            model.restore(saved)
        return self._reference["norm"]

    def relative_residual(self) -> float:
        """|F| / |F(uniform state)| of the model's state."""
        ref = self.reference_norm()
        self.load()
        norm = self.solver.residual_norm()
        return float(norm / ref) if ref > 0 else float(norm)

    def load(self) -> None:
        """w <- (V, A, e) of the model."""
        for u, part, dofs in self._parts:
            part.interpolate(u)
            self.w.x.array[dofs] = part.x.array
        self.w.x.scatter_forward()

    def store(self) -> None:
        """(V, A, e) of the model <- w, and the old state too."""
        for u, part, dofs in self._parts:
            part.x.array[:] = self.w.x.array[dofs]
            u.interpolate(part)
            u.x.scatter_forward()
        self.model.commit()

    def mass_matrix(self) -> Any:
        """M of m(w, z) = int (A q + e p), zero on the Dirichlet rows."""
        import dolfinx.fem.petsc as fem_petsc

        if not hasattr(self, "_M"):
            form = fem.form(ufl.derivative(self.mass(self.w), self.w))
            self._M = fem_petsc.assemble_matrix(form, bcs=self.bcs, diagonal=0.0)
            self._M.assemble()
        return self._M
