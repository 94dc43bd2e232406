"""Advection-reaction of the F-actin density A and of the strain measure e.

Both obey the conservative law

    du/dT + div(V u) = s - k u

with, for A, s = B and k = Gamma, and for e the strain relaxation law
    linear     (1 - e):          s = k = 1,
    quadratic  (1 - e)|1 - e|:   s = k = |1 - e_old|  (lagged: one linear solve a step).
A constant q in {0, 1} picks the law, so switching never recompiles.

Discretisation: backward Euler in time, continuous Lagrange elements with
SUPG stabilisation. tau = ((2|V|/h)^2 + k^2 + eps)^(-1/2) leaves out the
usual 2/dT term on purpose: the steady state of the time-stepping is then
independent of dT, and equal to the steady discrete problem.

Stress-compression feedback. V is computed from the previous A and e, so the
compression term u div V is lagged; where the elastic stress is large, that
lag is unstable unless dT is tiny (the 'stiff coupling' of large alpha).
With ``feedback`` = d(div V)/du (see
:func:`dolfinx_halo.forms.force_balance.compression_response`), the term
beta (u - u_old), beta = max(u_old * feedback, 0), is added to the Galerkin
part of the residual:
the stabilising part of the feedback taken implicitly, the destabilising
(contractile) part left explicit. It vanishes at a steady state, which is
therefore unchanged, and it is O(dT) in time.
"""

from typing import Any

import ufl


def strain_relaxation(e_old, q) -> tuple[Any, Any]:
    """(source, rate) of the strain law: linear for q = 0, quadratic for q = 1."""
    k = (1.0 - q) + q * abs(1.0 - e_old)
    return k, k


def supg_tau(ops, V, rate) -> Any:
    """tau = ((2|V|/h)^2 + rate^2 + eps)^(-1/2). (|V|^2 enters directly, so tau
    is smooth in V where V = 0 and a Newton Jacobian of it is finite.)"""
    v = ops.vec(V)
    return 1.0 / ufl.sqrt(4.0 * ufl.dot(v, v) / ops.h**2 + rate**2 + 1e-12)


def steady_residual(ops, u, V, source, rate) -> Any:
    """Strong steady residual div(V u) + k u - s = V.grad u + u div V + k u - s."""
    v = ops.vec(V)
    return ufl.dot(v, ops.grad(u)) + u * ops.div(V) + rate * u - source


def supg_test(ops, V, rate, w) -> Any:
    """SUPG test function w + tau V.grad w."""
    return w + supg_tau(ops, V, rate) * ufl.dot(ops.vec(V), ops.grad(w))


def residual(ops, u, u_old, V, dt, source, rate) -> Any:
    """Strong residual (u - u_old)/dT + V.grad u + u div V + k u - s."""
    return (u - u_old) / dt + steady_residual(ops, u, V, source, rate)


def advection_reaction(ops, u, w, u_old, V, dt, source, rate, feedback=None) -> tuple[Any, Any]:
    """Backward-Euler SUPG forms (a, L) of du/dT + div(V u) = s - k u:

        int R(u) w  +  int tau (V.grad w) R(u)  = 0   for all w,

    R the strong residual, split into the parts bilinear in (u, w) and the rest."""
    R = residual(ops, u, u_old, V, dt, source, rate)
    F = R * supg_test(ops, V, rate, w) * ops.J * ops.dx
    if feedback is not None:  # Galerkin part only: tau is not built for it
        F += ufl.max_value(u_old * feedback, 0.0) * (u - u_old) * w * ops.J * ops.dx
    return ufl.lhs(F), ufl.rhs(F)


def rate_l1(ops, u, u_old, dt) -> Any:
    """int |u - u_old| / dT: the volume L1 norm of the time derivative."""
    return abs(u - u_old) / dt * ops.J * ops.dx


def integral(ops, f) -> Any:
    """int f over the physical domain."""
    return f * ops.J * ops.dx


def boundary_influx(ops, V, u_b) -> Any:
    """-int (V.n) u_b over the assembling boundary: the flux of u carried in."""
    return -ufl.dot(ops.vec(V), ops.n) * u_b * ops.inflow * ops.J * ops.ds


def boundary_outflux(ops, V, u) -> Any:
    """int (V.n) u over the rest of the boundary: the flux of u carried out (into
    the centre a radial mesh leaves out; nothing elsewhere, where V.n = 0)."""
    return ufl.dot(ops.vec(V), ops.n) * u * (1.0 - ops.inflow) * ops.J * ops.ds
