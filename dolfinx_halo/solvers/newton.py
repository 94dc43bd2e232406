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

Rounding floor. On fine radial meshes (|F| sums terms of size ~ 1/h^2 weighted
by R^(d-1)) the residual cannot fall below ~1e-10 of its initial value in
double precision: the iterates wander at that floor (measured: sphere halo,
P2, 640 cells: 1.8e-10 to 3.1e-10 over 300 steps; 2560 cells: 3e-9, where
the correction stays at 5.5e-9 of |w| iteration after iteration, the noise of
the residual through J^-1). A solve that stalls there
is converged when the Newton correction itself is at rounding,
|dx|_inf <= STEP_RTOL max(|w|_inf, 1): the state is then known to that
relative accuracy whatever the residual says. Only a residual below
``floor_atol`` is tried this way.
"""

from typing import Any

import dolfinx.fem.petsc as fem_petsc
import numpy as np
import ufl
from dolfinx import fem
from petsc4py import PETSc

from ..compat import apply_lifting, petsc_vec, set_bc
from .fieldsplit import block_defaults, coupled, set_fields
from .linear import SolverError, set_default_options

#: chord(): the relative change of the shift (a0 / dT) beyond which the Jacobian is factorised again
CHORD_SHIFT_CHANGE = 0.3
#: a Newton correction this small relative to |w| is at rounding (see the module docstring)
STEP_RTOL = 1e-8


class NewtonSolver:
    """Solve F(w; z) = 0 for the Function ``w`` with Dirichlet ``bcs``.

    ``mass(u)`` gives the time-derivative form m(u, z) (linear in the test
    function), used by :meth:`ptc`: the shifted residual is
    F(w) + shift (m(w) - m(w_prev)). ``inertia(w, w_prev)``, if given,
    replaces m(w) - m(w_prev) there (a time derivative whose test function
    depends on w, as SUPG's does). ``petsc_options`` are defaults under
    ``prefix``; the user's options there win; ``banded`` systems (1D) are
    factorised by PETSc's LU at any size (solvers.direct)."""

    def __init__(self, F, w, bcs, mass, prefix="halo_snes_", petsc_options=None, inertia=None, banded=False):
        Z = w.function_space
        comm = Z.mesh.comm
        self.w, self.bcs, self.prefix, self.comm = w, list(bcs), prefix, comm
        self.w_prev = fem.Function(Z)
        self.shift = fem.Constant(Z.mesh, PETSc.ScalarType(0.0))  # 1/dT of a PTC step, 0: steady
        dm = inertia(w, self.w_prev) if inertia is not None else mass(w) - mass(self.w_prev)
        F_t = F + self.shift * dm
        self.F = fem.form(F_t)
        self.J = fem.form(ufl.derivative(F_t, w))
        self.b = fem_petsc.create_vector(self.F)
        self.A = fem_petsc.create_matrix(self.J)
        self.dx = self.b.duplicate()
        n = Z.dofmap.index_map.size_global * Z.dofmap.index_map_bs
        # the line search's step cap (maxstep 1e8 by default) would creep along linearly where A ~ r^p
        # reaches 1e15 at the inner end of a graded mesh
        defaults = {"snes_type": "newtonls", "snes_linesearch_type": "bt", "snes_linesearch_maxstep": 1e300,
                    "snes_max_it": 25,
                    "snes_rtol": 0.0, "snes_stol": 0.0, **coupled(comm, n, banded, Z.mesh.topology.dim), **(petsc_options or {})}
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
        self.iterative = set_fields(self.ksp, Z)  # a fieldsplit preconditioner: its fields
        if self.iterative:  # its blocks' options only then (marked used: no "Option left" at exit)
            block_defaults(prefix)
        self.tolerances = self.snes.getTolerances()  # (rtol, atol, stol, max_it): defaults + the user's
        self.iterations = 0  # Newton and PTC steps, all solves
        self.linear_iterations = self.linear_solves = 0  # KSP iterations, and solves, all solves
        self.floor = None  # |dx|/|w| when the last solve was accepted at the rounding floor
        self._chord, self.factorisations = None, 0  # chord(): the shift of the factorised Jacobian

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

    def residual_norm(self) -> float:
        """|F(w)| of the steady equations at the current w."""
        shift = float(self.shift.value)
        self.shift.value = 0.0
        self._residual(None, petsc_vec(self.w), self.b)
        self.shift.value = shift
        return self.b.norm()

    def jacobian(self) -> Any:
        """The assembled steady Jacobian at the current w (PETSc Mat, owned here)."""
        self.shift.value = 0.0
        self._jacobian(None, None, self.A, self.A)
        return self.A

    # -- solves -------------------------------------------------------------------
    def linear_solve(self, b, x) -> None:
        """x = A^-1 b with the KSP's operator as set (e.g. :meth:`jacobian`'s), counted; the
        caller checks the KSP's converged reason."""
        self.ksp.solve(b, x)
        self.linear_iterations += self.ksp.getIterationNumber()
        self.linear_solves += 1

    def correction_ratio(self) -> float:
        """|dx|_inf / max(|w|_inf, 1) of the Newton correction J dx = F at the current w."""
        norm = self.residual_norm()  # self.b = F(w)
        if not np.isfinite(norm):
            return np.inf
        J = self.jacobian()
        self.ksp.setOperators(J)
        try:
            self.linear_solve(self.b, self.dx)
        except PETSc.Error:
            return np.inf
        if self.ksp.getConvergedReason() <= 0:
            return np.inf
        x = petsc_vec(self.w)
        return self.dx.norm(PETSc.NormType.NORM_INFINITY) / max(x.norm(PETSc.NormType.NORM_INFINITY), 1.0)

    def chord(self, shift, w_prev, small, max_it=12, contraction=0.5) -> tuple[bool, int]:
        """Solve the shifted residual F(w) + shift (m(w) - m(w_prev)) = 0 from
        the current w (a time step: ``w_prev`` the array its history combines
        to) by chord iterations: the factorised Jacobian of an earlier w and
        shift is reused as long as the corrections shrink by ``contraction``
        an iteration, else it is assembled and factorised again at the
        current w (once per call). ``small(dx_array, rate)`` says when a
        correction is negligible, ``rate`` the last contraction factor (None
        after a factorisation: the iterate's remaining error is then about
        rate / (1 - rate) of the correction). Returns (converged, iterations); w holds the last
        iterate. :meth:`refactor` forces a new factorisation; so does a shift more than
        CHORD_SHIFT_CHANGE away from the factorised one's (a Jacobian of a step 64 times
        shorter, ~ shift m, made the first correction ~1/64 of Newton's and passed it as
        converged: the focused mesh's first steps froze the state)."""
        self.w_prev.x.array[:] = w_prev
        self.shift.value = shift
        x = petsc_vec(self.w)
        if self._chord is not None and abs(shift - self._chord) > CHORD_SHIFT_CHANGE * max(abs(shift), 1e-300):
            self._chord = None
        refreshed, previous = False, None
        for it in range(1, max_it + 1):
            if self._chord is None:
                self._jacobian(None, x, self.A, self.A)
                self.ksp.setOperators(self.A)
                self._chord, refreshed, previous = shift, True, None
                self.factorisations += 1
            self._residual(None, x, self.b)
            try:
                self.linear_solve(self.b, self.dx)
                ok = self.ksp.getConvergedReason() > 0
            except PETSc.Error:
                ok = False
            if not ok:
                return False, it
            x.axpy(-1.0, self.dx)
            self.w.x.scatter_forward()
            self.iterations += 1
            size = self.dx.norm()
            if not np.isfinite(size):
                return False, it
            if small(self.dx.getArray(), None if previous is None else size / previous):
                return True, it
            if previous is not None and size > contraction * previous:
                if refreshed:
                    return False, it
                self._chord = None  # too slow: a fresh Jacobian at the current iterate
            previous = size
        return False, max_it

    def refactor(self) -> None:
        """The next :meth:`chord` call assembles and factorises the Jacobian anew."""
        self._chord = None

    def solve(self, atol, floor_atol=None) -> tuple[bool | np.bool_, int, float]:
        """Newton (SNES, line search) from the current w until |F| <= atol, or
        until the correction is at rounding while |F| <= ``floor_atol`` (the
        rounding floor: see the module docstring; ``self.floor`` then holds
        |dx|/|w|, else None). Returns (converged, iterations, |F|); w holds the
        last iterate, or the first if a failed solve ended worse than it started."""
        self.floor = None
        self.shift.value = 0.0
        rtol, _, _, max_it = self.tolerances
        self.snes.setTolerances(atol=atol, rtol=rtol, max_it=max_it)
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
        self.linear_iterations += self.snes.getLinearSolveIterations()
        self.linear_solves += its
        norm = self.residual_norm()
        converged = self.snes.getConvergedReason() > 0 and np.isfinite(norm) and norm <= atol
        if not converged and not norm < start_norm:
            self.w.x.array[:] = start
            self.w.x.scatter_forward()
            norm = start_norm
        if not converged and floor_atol is not None and np.isfinite(norm) and norm <= floor_atol:
            ratio = self.correction_ratio()
            if ratio <= STEP_RTOL:
                converged, self.floor = True, float(ratio)
        return converged, its, norm

    def ptc(self, atol, dt0, max_steps=200, dt_max=1e12, observer=None, floor_atol=None) -> tuple[bool, int, float]:
        """Pseudo-transient continuation from the current w until |F| <= atol
        (see the module docstring). ``observer(step, dt, norm)`` hears of each
        accepted step. Returns (converged, steps, |F|). Without convergence, w
        is left at the iterate of smallest residual (near an unstable steady
        state the time steps are repelled from it; Newton from there may not).

        Each step assembles F once: at the start of a step w_prev = w, so the
        right-hand side F(w) + m(w - w_prev)/dT is the F(w) that judged the
        step before. Below ``floor_atol`` three steps without a halving of
        the residual end the continuation (the rounding floor: :meth:`solve`
        from the best iterate decides)."""
        x = petsc_vec(self.w)
        stalled = 0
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
                self.linear_solve(F_w, self.dx)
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
            stalled = stalled + 1 if floor_atol is not None and new <= floor_atol and new > 0.5 * norm else 0
            dt = min(dt * min(norm / max(new, 1e-300), 10.0), dt_max)
            norm = new
            if norm < best_norm:
                best[:], best_norm = self.w.x.array, norm
            if observer is not None:
                observer(steps, dt, norm)
            if stalled >= 3:
                break
        F_w.destroy()
        self.shift.value = 0.0
        self.iterations += steps + rejected
        if not (np.isfinite(norm) and norm <= atol) and best_norm < norm:
            self.w.x.array[:] = best
            norm = best_norm
        return bool(np.isfinite(norm) and norm <= atol), steps + rejected, norm
