"""The coupled steady equations for w = (V, A, e), for Newton's method and for
linear stability.

    F_V(w; v) = int sigma_v(V) : grad v + S(A, e) div v               (force balance)
    F_A(w; q) = int [div(V A) + Gamma A - B] (q + tau_A V.grad q)     (density, SUPG)
    F_e(w; p) = int [div(V e) + k(e) e - s(e)] (p + tau_e V.grad p)   (strain, SUPG)

with the same terms as the time steps of :mod:`.transport` and
:mod:`.force_balance` (the SUPG tau leaves out 1/dT, so these are exactly the
equations a converged pseudo-time run satisfies; the stress-compression
feedback term vanishes at a steady state and does not appear). The strain law
is taken at the current e: s = k = 1 (linear) or |1 - e| (quadratic).

The time derivative of the same system is M dw/dT = -F(w), with the mass form
m(w, z) = int (A q + e p) (no V: force balance is a constraint), so the
backward-Euler step of the coupled system is F(w) + m(w - w_old, z) / dT = 0,
and the growth rates of small perturbations of a steady state w* are the
eigenvalues sigma of  -J(w*) x = sigma M x.
"""

from typing import Any

from .force_balance import force_balance
from .transport import steady_residual as transport_residual
from .transport import strain_relaxation, supg_test


def steady_residual(ops, V, A, e, v, q, p, c) -> Any:
    """F(w; z) of the steady equations (see the module docstring): V, A, e the
    parts of the unknown, v, q, p of the test function, c the constants
    (alpha, Gamma, V0, M, B, nu, eta, eta_prime, q: the strain law)."""
    a, L = force_balance(ops, V, v, A, e, c)
    _, k = strain_relaxation(e, c.q)  # source = rate = k
    R_A = transport_residual(ops, A, V, c.B, c.Gamma)
    R_e = transport_residual(ops, e, V, k, k)
    return (a - L
            + R_A * supg_test(ops, V, c.Gamma, q) * ops.J * ops.dx
            + R_e * supg_test(ops, V, k, p) * ops.J * ops.dx)


def mass(ops, A, e, q, p) -> Any:
    """m(w, z) = int (A q + e p): the time-derivative form (V carries none)."""
    return (A * q + e * p) * ops.J * ops.dx


def time_derivative(ops, dA, de, V, e, q, p, c) -> Any:
    """int dA (q + tau_A V.grad q) + de (p + tau_e V.grad p): the time
    derivative (increments dA, de) tested with the SUPG test functions of the
    steady residual, so that F(w) + time_derivative / dT is the consistent
    (Petrov-Galerkin) semi-discretisation M(w) dw/dT = -F(w) of the transient
    equations; time-accurate coupled steps (the bdf2 strategy) use it."""
    _, k = strain_relaxation(e, c.q)
    return (dA * supg_test(ops, V, c.Gamma, q) + de * supg_test(ops, V, k, p)) * ops.J * ops.dx
