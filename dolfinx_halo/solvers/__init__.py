"""The PETSc solvers: linear (KSP), Newton (SNES, with pseudo-transient
continuation) and stability (SLEPc eigenvalues). Each has its own options
prefix and asserts convergence at every solve."""

from .linear import (DIRECT, ELLIPTIC, SMALL_SYSTEM, TRANSPORT, LinearSolver, SolverError, apply_petsc_args,
                     direct, options_given, set_default_options)

__all__ = ["DIRECT", "ELLIPTIC", "SMALL_SYSTEM", "TRANSPORT", "LinearSolver", "SolverError", "apply_petsc_args",
           "direct", "options_given", "set_default_options"]
