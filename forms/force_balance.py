"""Force balance (no inertia) for the network velocity V.

    div( sigma_v(V) + S I ) = 0,
    sigma_v(V) = eta (grad V + grad V^T) + eta' (div V) I      (viscous stress)
    S          = alpha A_+^nu (1 - e) + M A                    (elastic + myosin)

Lengths are scaled by the droplet radius, times by 1/lambda and stresses by
the effective viscosity eta_bar = 2 eta + eta', so the defaults eta = 1,
eta' = -1 give the paper's 2D equation  Laplace(V) + grad S = 0  and, in radial
symmetry, (R^(1-d) (R^(d-1) V)')' + S' = 0 (only eta_bar matters there).
A_+ = max(A, A_FLOOR) keeps A^nu real where a stabilised A dips below zero,
and its derivative finite (nu A_+^(nu - 1) is 0 * inf = NaN at A_+ = 0 when
nu = 0; the floor 1e-300 changes no value that matters).
"""

from typing import Any

import ufl

#: the smallest density in the elastic modulus A_+^nu
A_FLOOR = 1e-300


def viscous_stress(ops, V, eta, eta_prime) -> Any:
    """sigma_v = eta (grad V + grad V^T) + eta' (div V) I."""
    G = ops.grad_vec(V)
    return eta * (G + G.T) + eta_prime * ufl.tr(G) * ufl.Identity(G.ufl_shape[0])


def elastic_stress(A, e, alpha, nu) -> Any:
    """Isotropic elastic stress G(A)(1 - e) with G = alpha A_+^nu, A_+ = max(A, A_FLOOR)."""
    return alpha * ufl.max_value(A, A_FLOOR) ** nu * (1.0 - e)


def myosin_stress(A, M) -> Any:
    """Isotropic active (contractile) stress M A."""
    return M * A


def isotropic_stress(A, e, alpha, nu, M) -> Any:
    """S = alpha A_+^nu (1 - e) + M A, the stress that drives the flow."""
    return elastic_stress(A, e, alpha, nu) + myosin_stress(A, M)


def compression_response(A, e, c) -> tuple[Any, Any]:
    """(dS/dA, dS/de) / (2 eta + eta'): how div V answers a local change of S.

    Taking the divergence of the force balance gives
    (2 eta + eta') Laplace(div V) + Laplace(S) = 0, so a local change dS of
    the isotropic stress changes the compression rate by -dS / (2 eta + eta')
    up to a smooth harmonic part (exactly, up to a constant, in radial
    symmetry, where div V + S / (2 eta + eta') is uniform). The transport steps
    use it to treat the stiff stress-compression feedback implicitly."""
    kappa = 1.0 / (2.0 * c.eta + c.eta_prime)
    A_pos = ufl.max_value(A, A_FLOOR)
    dS_dA = c.alpha * c.nu * A_pos ** (c.nu - 1.0) * (1.0 - e) + c.M
    dS_de = -c.alpha * A_pos ** c.nu
    return kappa * dS_dA, kappa * dS_de


def effective_viscous_stress(ops, V, eta, eta_prime) -> Any:
    """(2 eta + eta') div V: with S, the radial stress that force balance keeps
    constant in radial symmetry (the 'viscous stress' of the paper's Fig. 4)."""
    return (2.0 * eta + eta_prime) * ops.div(V)


def force_balance(ops, V, w, A, e, c) -> tuple[Any, Any]:
    """Bilinear and linear forms of the force balance, tested with w (w = 0 where
    V is prescribed):  a(V, w) = int sigma_v(V) : grad w,  L(w) = -int S div w.

    On a radial mesh that leaves out the centre (``ops.inner`` = r_min) the inner
    end carries the traction of the centre's local flow V ~ -k r^a (a =
    c.inner_exponent: 1 at a stagnation point, 1 - d/2 where myosin drives a
    singular centre), sigma_rr = (2 eta a + eta' (a + d - 1)) V / r:
    a += sigma_rr w J,  L -= S w J at r_min.
    ``c`` holds the constants eta, eta_prime, alpha, nu, M and inner_exponent."""
    a = ufl.inner(viscous_stress(ops, V, c.eta, c.eta_prime), ops.grad_vec(w)) * ops.J * ops.dx
    S = isotropic_stress(A, e, c.alpha, c.nu, c.M)
    L = -S * ops.div(w) * ops.J * ops.dx
    if ops.inner is not None:
        end = (1.0 - ops.inflow) * ops.J  # the inner end only
        k, d = c.inner_exponent, ops.radial_dim
        a += (2.0 * c.eta * k + c.eta_prime * (k + d - 1.0)) * V / ops.r * w * end * ops.ds
        L -= S * w * end * ops.ds
    return a, L
