"""PETSc linear solvers: one KSP per equation, each with its own options prefix,
convergence checked at every solve.

Prefixes: ``halo_V_`` force balance, ``halo_A_`` density, ``halo_e_`` strain,
``halo_proj_`` L2 projections for output (``halo_snes_`` and ``halo_eps_`` are
the Newton and eigenvalue solvers, see :mod:`.newton`, :mod:`.stability`).
Any PETSc option given on the command line under a prefix overrides the
defaults set here.
"""

from contextlib import contextmanager
from typing import Any, Iterator

import dolfinx.fem.petsc as fem_petsc
from dolfinx import fem
from petsc4py import PETSc

from ..compat import petsc_vec

#: direct solves: radial systems, and 2D matrices that are factorised once
DIRECT = {"ksp_type": "preonly", "pc_type": "lu", "pc_factor_mat_solver_type": "mumps"}
#: up to this many unknowns, one process factorises with PETSc's own LU
SMALL_SYSTEM = 5000


def direct(comm, size, banded=False) -> dict[str, Any]:
    """Direct-solve options for a system of ``size`` unknowns on ``comm``.
    MUMPS costs about 0.8 ms a call even on a 401-dof matrix; PETSc's own
    (sequential) LU made the radial time loop 4.3x faster with the same
    answers. So: PETSc's LU on one process for small systems and for
    ``banded`` ones of any size (radial: 1280 cells, 5123 unknowns, the
    eigenvalue solve 0.05 s against 0.9 s with MUMPS), MUMPS otherwise (in
    parallel, and for the 2D/3D meshes, where it wins)."""
    if comm.size == 1 and (banded or size <= SMALL_SYSTEM):
        # rows near the inner end of a graded radial mesh carry the volume element r^(d-1) h ~ 1e-18:
        # not zero pivots (PETSc's default test is 2.2e-14, absolute); a singular matrix still shows
        # in the residual check of every preonly solve
        return {"ksp_type": "preonly", "pc_type": "lu", "pc_factor_mat_solver_type": "petsc",
                "pc_factor_zeropivot": 1e-300}
    return dict(DIRECT)
#: iterative defaults for 2D/3D meshes
ELLIPTIC = {"ksp_type": "cg", "pc_type": "hypre", "pc_hypre_type": "boomeramg", "ksp_rtol": 1e-10}
TRANSPORT = {"ksp_type": "gmres", "pc_type": "bjacobi", "sub_pc_type": "ilu", "ksp_rtol": 1e-9}
#: a solve with no iterations of its own (preonly: a direct solve, or what the user
#: made of it) is accepted when |b - A x| / |b| is below this
DIRECT_RESIDUAL = 1e-8


class SolverError(RuntimeError):
    """A linear solve did not converge, or produced non-finite values."""


def set_default_options(prefix, defaults) -> list[str]:
    """Put defaults in PETSc's options database unless the user set them;
    returns the keys it added (remove them after use, so that one solver's
    defaults never leak into another with the same prefix)."""
    opts = PETSc.Options()
    added = []
    for key, value in defaults.items():
        if not opts.hasName(prefix + key):
            opts[prefix + key] = value
            added.append(prefix + key)
    return added


def apply_petsc_args(args) -> None:
    """Insert command-line style PETSc options ['-key', 'value', '-flag', ...]."""
    opts = PETSc.Options()
    i = 0
    while i < len(args):
        key = args[i]
        if not key.startswith("-"):
            raise ValueError(f"PETSc option must start with '-': {key!r}")
        value = None
        if i + 1 < len(args) and not (args[i + 1].startswith("-") and not _is_number(args[i + 1])):
            value = args[i + 1]
            i += 1
        opts[key.lstrip("-")] = "" if value is None else value
        i += 1


@contextmanager
def options_given(options: dict[str, Any]) -> Iterator[None]:
    """PETSc options (full keys, prefix included) as if given on the command line, for the
    solves inside the block only (the bench: one direct solver package against another)."""
    opts = PETSc.Options()
    for key, value in options.items():
        opts[key] = value
    try:
        yield
    finally:
        for key in options:
            opts.delValue(key)


def _is_number(s):
    try:
        float(s)
        return True
    except ValueError:
        return False


class LinearSolver:
    """Solve a(u, w) = L(w) with Dirichlet bcs into the Function ``u``.

    With ``constant_matrix`` the matrix is assembled (and factorised or its
    preconditioner set up) once; each solve then assembles only the right-hand
    side. Otherwise the matrix is re-assembled into the same storage each solve."""

    def __init__(self, a, L, bcs, u, prefix, defaults, constant_matrix=False):
        self.a, self.L = fem.form(a), fem.form(L)
        self.bcs, self.u, self.prefix = list(bcs), u, prefix
        self.constant_matrix = constant_matrix
        self.A = fem_petsc.create_matrix(self.a)
        self.b = fem_petsc.create_vector(self.L)
        self.defaults = dict(defaults)
        comm = u.function_space.mesh.comm
        self.ksp = PETSc.KSP().create(comm)
        self.ksp.setOptionsPrefix(prefix)
        self.ksp.setOperators(self.A)
        self.A.setOptionsPrefix(prefix)
        self._set_from_options()
        if self.ksp.getType() != PETSc.KSP.Type.PREONLY:
            # the Function holds the last step's solution: a good first guess
            self.ksp.setInitialGuessNonzero(True)
        self.iterations = 0
        self._assembled = False

    def _set_from_options(self):
        """The user's options under this prefix, else this solver's defaults."""
        added = set_default_options(self.prefix, self.defaults)
        try:
            self.ksp.setFromOptions()
        finally:
            opts = PETSc.Options()
            for key in added:
                opts.delValue(key)

    def assemble_matrix(self) -> None:
        self.A.zeroEntries()
        fem_petsc.assemble_matrix(self.A, self.a, bcs=self.bcs)  # type: ignore[misc]  # a singledispatch overload
        self.A.assemble()
        self._assembled = True

    def solve(self) -> Any:
        if not (self.constant_matrix and self._assembled):
            self.assemble_matrix()
        with self.b.localForm() as b_local:
            b_local.set(0.0)
        fem_petsc.assemble_vector(self.b, self.L)
        fem_petsc.apply_lifting(self.b, [self.a], bcs=[self.bcs])
        self.b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        fem_petsc.set_bc(self.b, self.bcs)
        x = petsc_vec(self.u)
        try:
            self.ksp.solve(self.b, x)
        except PETSc.Error as err:  # e.g. a factorisation of non-finite entries
            self._reset()
            raise SolverError(f"KSP '{self.prefix}' failed: {err}") from err
        reason = self.ksp.getConvergedReason()
        if reason <= 0:
            self._reset()
            raise SolverError(f"KSP '{self.prefix}' did not converge (reason {reason}, "
                              f"{self.ksp.getIterationNumber()} iterations)")
        if self.ksp.getType() == PETSc.KSP.Type.PREONLY:
            self._check_residual(x)
        self.u.x.scatter_forward()
        self.iterations += self.ksp.getIterationNumber()
        return self.u

    def _check_residual(self, x):
        """PETSc calls any preonly solve converged: check |b - A x| / |b| (one
        matrix product, ~5 % of a triangular solve pair)."""
        if not hasattr(self, "_r"):
            self._r = self.b.duplicate()
        self.A.mult(x, self._r)
        self._r.aypx(-1.0, self.b)
        rnorm, bnorm = self._r.norm(), self.b.norm()
        rel = rnorm / bnorm if bnorm > 0 else rnorm
        if not rel <= DIRECT_RESIDUAL:  # NaN too
            pc = self.ksp.getPC().getType()
            self._reset()
            raise SolverError(f"KSP '{self.prefix}' (preonly, pc {pc}): relative residual |b - A x| / |b| = "
                              f"{rel:.3g} above {DIRECT_RESIDUAL:g}: not a solution; check the "
                              f"-{self.prefix} options")

    def _reset(self):
        """Forget a failed factorisation or preconditioner, so that the next
        solve (from a sane state) sets them up afresh."""
        self.ksp.reset()
        self.ksp.setOperators(self.A)
        self._set_from_options()
        self._assembled = False
