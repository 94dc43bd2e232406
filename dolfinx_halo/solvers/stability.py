"""Linear stability of a steady state w* of M dw/dT = -F(w) (SLEPc, options
prefix ``halo_eps_``).

Small perturbations grow like exp(sigma T) with sigma an eigenvalue of

    -J x = sigma M x,      J = dF/dw at w*,  M the mass matrix of (A, e).

M is singular (the force balance has no time derivative, and Dirichlet rows
carry none), so the problem is solved inverted, M x = mu (-J) x with
mu = 1/sigma: the infinite eigenvalues become mu = 0 and -J is invertible at
a regular steady state. M is zero outside the rows and columns of the free
(A, e) dofs (its support, k of the n unknowns), so (-J)^-1 M has non-zero
columns there only and its non-zero eigenvalues are those of its k x k block
P = [(-J)^-1 M] restricted to the support (V is eliminated exactly, not
approximated). On one process and up to DENSE_MAX support dofs, P is formed
by one sparse LU of -J and k solves, and every eigenvalue is computed densely
(LAPACK), so the rightmost one is exact; larger problems get the ``nev``
eigenvalues of largest |mu| (smallest |sigma|: the slow modes near the
origin, where a steady state loses stability as a parameter changes) by
SLEPc's Krylov-Schur. (SLEPc's own dense solver fails to sort the infinite
eigenvalues of this pencil: LAPACK tgexc, info = 1.)
"""

from typing import Any

import numpy as np
from petsc4py import PETSc
# imported (SlepcInitialize) on every rank at once: a first import on one rank
# of a sweep (its own COMM_SELF Model) left SLEPc's collective clean-up on
# PETSC_COMM_WORLD to that rank alone, which hung the run (measured: demo_phase)
from slepc4py import SLEPc

from .linear import set_default_options

#: the largest support (free A and e dofs) solved densely: 320 at 160 radial cells,
#: 0.09 s with OpenBLAS here (640: 0.66 s; Krylov-Schur 2-7 ms at 160-640 cells)
DENSE_MAX = 330
#: |(-J) X - B| / |B| accepted from the LU solves that form P
SOLVE_RESIDUAL = 1e-8


def growth_rates(J, M, nev=8, prefix="halo_eps_", banded=False) -> tuple[np.ndarray, str]:
    """Eigenvalues sigma of -J x = sigma M x (complex numpy array, rightmost
    first) and the method used ('dense' or 'krylov-schur')."""
    comm = J.getComm()
    support = _support(M)
    if comm.size == 1 and support.size <= DENSE_MAX:
        mus = np.linalg.eigvals(_restricted_inverse(J, M, support))
        method = "dense"
    else:
        mus, method = _krylov_schur(J, M, nev, prefix, banded), "krylov-schur"
    scale = np.max(np.abs(mus)) if mus.size else 0.0
    mus = mus[np.abs(mus) > 1e-10 * max(scale, 1e-300)]  # mu = 0: the infinite eigenvalues
    sigma = 1.0 / mus
    order = np.argsort(-sigma.real, kind="stable")
    return sigma[order], method


def _support(M):
    """Indices of the rows of M (symmetric) with a non-zero diagonal: the free (A, e) dofs."""
    diagonal = M.getDiagonal()
    support = np.flatnonzero(diagonal.getArray() != 0.0)
    diagonal.destroy()
    return support


def _restricted_inverse(J, M, support):
    """P = [(-J)^-1 M] on the rows and columns of ``support`` (one process):
    one LU factorisation of -J (PETSc's own), solved for the k columns of M
    on the support, each solve checked (|(-J) X - B| / |B| <= SOLVE_RESIDUAL)."""
    n, k = J.getSize()[0], support.size
    indptr, indices, data = M.getValuesCSR()
    position = np.full(n, -1)
    position[support] = np.arange(k)
    rows = np.repeat(np.arange(n), np.diff(indptr))
    inside = position[indices] >= 0
    columns = np.zeros((n, k), order="F")
    columns[rows[inside], position[indices[inside]]] = data[inside]  # M[:, support], M symmetric
    comm = PETSc.COMM_SELF
    minus_J = J.copy()
    minus_J.scale(-1.0)
    B = PETSc.Mat().createDense((n, k), array=columns, comm=comm)
    X = PETSc.Mat().createDense((n, k), comm=comm)
    X.setUp()
    ksp = PETSc.KSP().create(comm)
    ksp.setOperators(minus_J)
    ksp.setType("preonly")
    ksp.getPC().setType("lu")
    ksp.getPC().setFactorSolverType("petsc")
    ksp.setUp()
    ksp.getPC().getFactorMatrix().matSolve(B, X)
    solved = X.getDenseArray().copy()
    R = minus_J.matMult(X)
    residual = np.linalg.norm(R.getDenseArray() - columns) / max(np.linalg.norm(columns), 1e-300)
    for obj in (R, X, B, ksp, minus_J):
        obj.destroy()
    if not residual <= SOLVE_RESIDUAL:
        raise RuntimeError(f"LU solves of -J for the eigenvalues: relative residual {residual:.2g}")
    return solved[support, :]


def _krylov_schur(J, M, nev, prefix, banded=False):
    """The nev largest |mu| of M x = mu (-J) x (SLEPc; -J factorised by LU)."""
    from .linear import direct

    comm = J.getComm()
    minus_J = J.copy()
    minus_J.scale(-1.0)
    eps = SLEPc.EPS().create(comm)
    eps.setOptionsPrefix(prefix)
    eps.setOperators(M, minus_J)
    eps.setProblemType(SLEPc.EPS.ProblemType.GNHEP)
    eps.setType(SLEPc.EPS.Type.KRYLOVSCHUR)
    eps.setDimensions(nev=nev)
    eps.setWhichEigenpairs(SLEPc.EPS.Which.LARGEST_MAGNITUDE)
    ksp = eps.getST().getKSP()
    options = direct(comm, J.getSize()[0], banded)
    ksp.setType(options["ksp_type"])
    ksp.getPC().setType(options["pc_type"])
    ksp.getPC().setFactorSolverType(options["pc_factor_mat_solver_type"])
    added = set_default_options(prefix, {})
    eps.setFromOptions()
    for key in added:
        PETSc.Options().delValue(key)
    eps.solve()
    mus = np.array([eps.getEigenvalue(i) for i in range(eps.getConverged())], dtype=complex)
    eps.destroy()
    minus_J.destroy()
    return mus

def stability_report(sigma, method, tol=1e-8) -> dict[str, Any]:
    """The summary.json 'stability' entry: max Re sigma, the leading
    eigenvalues, stable / unstable, and oscillatory if the leading one has an
    imaginary part. Re sigma within ``tol`` (relative to the largest |sigma|
    found) of 0 counts as marginal."""
    if sigma.size == 0:
        return {"computed": False, "reason": "no finite eigenvalue found", "method": method}
    lead = sigma[0]
    scale = max(1.0, float(np.max(np.abs(sigma))))
    marginal = abs(lead.real) <= tol * scale
    return {
        "computed": True,
        "method": method,
        "max_real": float(lead.real),
        "leading": [[float(s.real), float(s.imag)] for s in sigma[:6]],
        "stable": bool(lead.real < 0 and not marginal),
        "marginal": bool(marginal),
        "oscillatory": bool(abs(lead.imag) > 1e-8 * max(1.0, abs(lead.real))),
        "count": int(sigma.size),
    }
