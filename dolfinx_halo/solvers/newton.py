"""Newton's method for a nonlinear residual F(w; z) = 0 (PETSc SNES, options
prefix ``halo_snes_``), globalised by pseudo-transient continuation (PTC).

PTC solves, from a poor initial state, the backward-Euler steps

    F(w) + m(w - w_prev) / dT = 0,     one Newton step each,

of the time-dependent system M dw/dT = -F(w), with the step grown by
switched evolution relaxation (SER): dT_new = dT |F(w_prev)| / |F(w)|, so
that it becomes Newton's method (dT -> infinity) as the residual falls. A step
whose residual grows more than threefold, or turns non-finite, is rejected and
retried at a quarter of dT.

Residual norms are the 2-norm of the assembled residual vector with the
Dirichlet rows replaced by w - g (what SNES sees).
"""

import dolfinx.fem.petsc as fem_petsc
import numpy as np
import ufl
from dolfinx import fem
from petsc4py import PETSc

from ..compat import apply_lifting, petsc_vec, set_bc
from .linear import SolverError, direct, set_default_options


class NewtonSolver:
    """Solve F(w; z) = 0 for the Function ``w`` with Dirichlet ``bcs``.

    ``mass(u)`` gives the time-derivative form m(u, z) (linear in the test
    function), used by :meth:`ptc`. ``petsc_options`` are defaults under
    ``prefix``; the user's options there win."""

    def __init__(self, F, w, bcs, mass, prefix="halo_snes_", petsc_options=None):
        Z = w.function_space
        comm = Z.mesh.comm
        self.w, self.bcs, self.prefix, self.comm = w, list(bcs), prefix, comm
        self.w_prev = fem.Function(Z)
        self.shift = fem.Constant(Z.mesh, PETSc.ScalarType(0.0))  # 1/dT of a PTC step, 0: steady
        F_t = F + self.shift * (mass(w) - mass(self.w_prev))
        self.F = fem.form(F_t)
        self.J = fem.form(ufl.derivative(F_t, w))
        self.b = fem_petsc.create_vector(self.F)
        self.A = fem_petsc.create_matrix(self.J)
        self.dx = self.b.duplicate()
        n = Z.dofmap.index_map.size_global * Z.dofmap.index_map_bs
        defaults = {"snes_type": "newtonls", "snes_linesearch_type": "bt", "snes_max_it": 25,
                    "snes_rtol": 0.0, "snes_stol": 0.0, **direct(comm, n, Z.mesh.topology.dim == 1), **(petsc_options or {})}
        self.snes = PETSc.SNES().create(comm)
        self.snes.setOptionsPrefix(prefix)
        self.snes.setFunction(self._residual, self.b)
        self.snes.setJacobian(self._jacobian, self.A)
        added = set_default_options(prefix, defaults)
        try:
            self.snes.setFromOptions()
        finally:
            for key in added:
                PETSc.Options().delValue(key)
        self.ksp = self.snes.getKSP()
        self.iterations = 0  # Newton and PTC steps, all solves

    # -- assembly (also the SNES callbacks) -------------------------------------
    def _residual(self, snes, x, b):
        x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        if x.handle != petsc_vec(self.w).handle:
            x.copy(petsc_vec(self.w))
            self.w.x.scatter_forward()
        with b.localForm() as b_local:
            b_local.set(0.0)
        fem_petsc.assemble_vector(b, self.F)
        apply_lifting(b, [self.J], [self.bcs], [x], -1.0)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        set_bc(b, self.bcs, x, -1.0)

    def _jacobian(self, snes, x, A, P):
        A.zeroEntries()
        fem_petsc.assemble_matrix(A, self.J, bcs=self.bcs)
        A.assemble()

    def residual_norm(self):
        """|F(w)| of the steady equations at the current w."""
        shift = float(self.shift.value)
        self.shift.value = 0.0
        self._residual(None, petsc_vec(self.w), self.b)
        self.shift.value = shift
        return self.b.norm()

    def jacobian(self):
        """The assembled steady Jacobian at the current w (PETSc Mat, owned here)."""
        self.shift.value = 0.0
        self._jacobian(None, None, self.A, self.A)
        return self.A

    # -- solves -------------------------------------------------------------------
    def solve(self, atol):
        """Newton (SNES, line search) from the current w until |F| <= atol.
        Returns (converged, iterations, |F|); w holds the last iterate, or the
        first if a failed solve ended worse than it started."""
        self.shift.value = 0.0
        self.snes.setTolerances(atol=atol)
        x = petsc_vec(self.w)
        start, start_norm = self.w.x.array.copy(), self.residual_norm()
        try:
            self.snes.solve(None, x)
        except PETSc.Error as err:
            self.snes.reset()
            raise SolverError(f"SNES '{self.prefix}' failed: {err}") from err
        self.w.x.scatter_forward()
        its = self.snes.getIterationNumber()
        self.iterations += its
        norm = self.residual_norm()
        converged = self.snes.getConvergedReason() > 0 and np.isfinite(norm) and norm <= atol
        if not converged and not norm < start_norm:
            self.w.x.array[:] = start
            norm = start_norm
        return converged, its, norm

    def ptc(self, atol, dt0, max_steps=200, dt_max=1e12, observer=None):
        """Pseudo-transient continuation from the current w until |F| <= atol
        (see the module docstring). ``observer(step, dt, norm)`` hears of each
        accepted step. Returns (converged, steps, |F|). Without convergence, w
        is left at the iterate of smallest residual (near an unstable steady
        state the time steps are repelled from it; Newton from there may not).

        Each step assembles F once: at the start of a step w_prev = w, so the
        right-hand side F(w) + m(w - w_prev)/dT is the F(w) that judged the
        step before."""
        x = petsc_vec(self.w)
        norm = self.residual_norm()  # self.b = F(w)
        F_w = self.b.copy()
        best, best_norm = self.w.x.array.copy(), norm
        dt, steps, rejected = dt0, 0, 0
        while np.isfinite(norm) and norm > atol and steps + rejected < max_steps:
            self.w_prev.x.array[:] = self.w.x.array
            self.shift.value = 0.0 if dt >= dt_max else 1.0 / dt
            self._jacobian(None, x, self.A, self.A)
            self.ksp.setOperators(self.A)
            try:
                self.ksp.solve(F_w, self.dx)
                ok = self.ksp.getConvergedReason() > 0
            except PETSc.Error:
                ok = False
            if ok:
                x.axpy(-1.0, self.dx)
                self.w.x.scatter_forward()
                new = self.residual_norm()
            if not ok or not np.isfinite(new) or new > 3.0 * norm:
                self.w.x.array[:] = self.w_prev.x.array  # reject: back (F_w still holds F(w)), shorter step
                rejected += 1
                dt /= 4.0
                if dt < 1e-12 * dt0:
                    break
                continue
            self.b.copy(F_w)
            steps += 1
            dt = min(dt * min(norm / max(new, 1e-300), 10.0), dt_max)
            norm = new
            if norm < best_norm:
                best[:], best_norm = self.w.x.array, norm
            if observer is not None:
                observer(steps, dt, norm)
        F_w.destroy()
        self.shift.value = 0.0
        self.iterations += steps + rejected
        if not (np.isfinite(norm) and norm <= atol) and best_norm < norm:
            self.w.x.array[:] = best
            norm = best_norm
        return bool(np.isfinite(norm) and norm <= atol), steps + rejected, norm

    def destroy(self):
        self.snes.destroy()
        self.A.destroy()
        self.b.destroy()
        self.dx.destroy()
