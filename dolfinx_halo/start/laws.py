"""The cells' laws along their characteristics, compiled (numba): what one step of the
march evaluates several times (docs/numerics.md, "What the start does").

The state of n cells is y = (x_1..x_n, a_1..a_n, b_1..b_n) (:mod:`.cells`: a regular
cell (volume, A, e), a dense one (mass, 1 / A, e / A), the last the boundary cell's
(volume, mass, e content)); ``inv`` marks the dense cells; ``P`` the parameters as
packed by :func:`packed`. With D = k (C - S) and C = (sum S vol - d V0 / k) / sum vol:

    regular:  dx = D x,               da = B - a (Gamma + D),            db = R(e) - e D
    dense:    dx = B x a - Gamma x,   da = -B a^2 + Gamma a + k u (C - S),
              db = u R(e) + b (Gamma - B a)
    boundary: dx = d V0 + D vol,      da = d V0 + B vol - Gamma mass,    db = d V0 e_b + R(e) vol

(u S = alpha A^nu (u - b) + M, taken as u times S, stays finite as u -> 0 up to A ~ 1e100).
Arithmetic follows numpy's rules (a trial stage out of range gives inf or nan, which the
error control rejects).
"""

import numpy as np

from .integrator import DP_A, DP_E, ROS_D, ROS_E32, jit, norm, structured_apply, structured_solver

#: where each parameter sits in P
ALPHA, NU, M, B, GAMMA, K, D, V0, E_B, QUADRATIC = range(10)


def packed(params, d: int, V0: float) -> np.ndarray:
    """P for the laws: the parameters, k = 1 / (2 eta + eta'), the dimension and the
    boundary speed V0 (in droplet radii)."""
    return np.array([params.alpha, params.nu, params.M, params.B, params.Gamma,
                     1.0 / (2.0 * params.eta + params.eta_prime), float(d), float(V0), params.e_b,
                     1.0 if params.relaxation == "quadratic" else 0.0])


@jit
def fields(y, inv, e_b) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(volume, A, e) of each cell (the boundary cell's from its contents; A = 1, e = e_b
    while it is empty)."""
    n = len(y) // 3
    vol, A, e = np.empty(n), np.empty(n), np.empty(n)
    for j in range(n - 1):
        x, a, b = y[j], y[n + j], y[2 * n + j]
        if inv[j]:
            A[j] = 1.0 / a
            e[j] = b * A[j]
            vol[j] = x * a
        else:
            A[j], e[j], vol[j] = a, b, x
    vb, mb, nb = y[n - 1], y[2 * n - 1], y[3 * n - 1]
    vol[n - 1] = vb
    if vb > 1e-300:
        A[n - 1], e[n - 1] = mb / vb, nb / vb
    else:
        A[n - 1], e[n - 1] = 1.0, e_b
    return vol, A, e


@jit
def _S(A, e, P) -> float:
    """S = alpha A_+^nu (1 - e) + M A."""
    if P[ALPHA] == 0.0:
        return P[M] * A
    return P[ALPHA] * max(A, 1e-300) ** P[NU] * (1.0 - e) + P[M] * A


@jit
def _relax(e, P) -> float:
    return (1.0 - e) * abs(1.0 - e) if P[QUADRATIC] else 1.0 - e


@jit
def stresses(y, inv, P) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    """(vol, A, e, S) of each cell and C = (sum S vol - d V0 / k) / sum vol (the boundary
    flux over the cells' own volume)."""
    vol, A, e = fields(y, inv, P[E_B])
    S = np.empty(len(vol))
    Svol, W = 0.0, 0.0
    for j in range(len(vol)):
        S[j] = _S(A[j], e[j], P)
        Svol += S[j] * vol[j]
        W += vol[j]
    return vol, A, e, S, (Svol - P[D] * P[V0] / P[K]) / W


@jit
def local(y, inv, P, C, fields_S) -> np.ndarray:
    """The rates (3n) of each cell from its own state and C (the module docstring);
    ``fields_S`` its (vol, A, e, S) (:func:`stresses`). u S = alpha A^nu (u - b) + M is
    taken as u times S."""
    n = len(y) // 3
    vol, A, e, S = fields_S
    out = np.empty(3 * n)
    k, B_, G = P[K], P[B], P[GAMMA]
    for j in range(n):
        x, a, b = y[j], y[n + j], y[2 * n + j]
        Dj = k * (C - S[j])
        if j == n - 1:
            inflow = P[D] * P[V0]
            out[j] = inflow + Dj * vol[j]
            out[n + j] = inflow + B_ * vol[j] - G * a
            out[2 * n + j] = inflow * P[E_B] + _relax(e[j], P) * vol[j]
        elif inv[j]:
            uR = a * _relax(e[j], P) if P[QUADRATIC] else a - b  # u R(e), regular at u -> 0
            out[j] = B_ * x * a - G * x
            out[n + j] = -B_ * a * a + a * G + k * a * (C - S[j])
            out[2 * n + j] = uR + b * (G - B_ * a)
        else:
            out[j] = Dj * x
            out[n + j] = B_ - a * (G + Dj)
            out[2 * n + j] = _relax(e[j], P) - e[j] * Dj
    return out


@jit
def rates(y, inv, P) -> np.ndarray:
    """dy/dt of every cell (C from the state)."""
    vol, A, e, S, C = stresses(y, inv, P)
    return local(y, inv, P, C, (vol, A, e, S))


@jit
def jacobian(y, inv, P) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """dy/dt's Jacobian as (blocks (n, 3, 3): each cell's own d(rates)/d(x, a, b) at
    fixed C, F (3n): d(rates)/dC, c (3n): dC/dy): J = blockdiag + F c^T (finite
    differences, a step of 1e-7 of each value)."""
    n = len(y) // 3
    vol, A, e, S, C = stresses(y, inv, P)
    f0 = local(y, inv, P, C, (vol, A, e, S))
    W = np.sum(vol)
    blocks, c = np.empty((n, 3, 3)), np.empty(3 * n)
    for j in range(3):
        moved = y.copy()
        h = np.empty(n)
        for i in range(n):
            h[i] = 1e-7 * max(abs(y[j * n + i]), 1e-12)
            moved[j * n + i] += h[i]
        vol1, A1, e1, S1, _ = stresses(moved, inv, P)
        f1 = local(moved, inv, P, C, (vol1, A1, e1, S1))
        for i in range(n):
            for r in range(3):
                blocks[i, r, j] = (f1[r * n + i] - f0[r * n + i]) / h[i]
            dS = S1[i] * vol1[i] - S[i] * vol[i]
            c[j * n + i] = (dS - C * (vol1[i] - vol[i])) / (h[i] * W)
    dC = 1e-7 * max(abs(C), 1.0)
    F = (local(y, inv, P, C + dC, (vol, A, e, S)) - f0) / dC
    return blocks, F, c



# -- the march's two steps of these laws (written here, not given f: a compiled function passed as
# an argument cannot be cached) ---------------------------------------------------------------------
@jit
def dp54(y, dt, rtol, inv, P) -> tuple[np.ndarray, float]:
    """(y after dt, the error norm) of Dormand-Prince 5(4) on :func:`rates`: RMS of the
    embedded error over rtol (|y| + 1e-3); a step is accepted at a norm <= 1."""
    ks = np.empty((7, len(y)))
    for i in range(7):
        z = y.copy()
        for j in range(i):
            if DP_A[7 * i + j] != 0.0:
                z += dt * DP_A[7 * i + j] * ks[j]
        ks[i] = rates(z, inv, P)
    y5, err = y.copy(), np.zeros(len(y))
    for j in range(7):
        y5 += dt * DP_A[42 + j] * ks[j]
        err += dt * DP_E[j] * ks[j]
    return y5, norm(err, y, y5, rtol)


@jit
def rosenbrock23(y, dt, rtol, inv, P, blocks, F, c) -> tuple[np.ndarray, float]:
    """(y after dt, the error norm) of one step of Shampine and Reichelt's Rosenbrock triple
    (MATLAB's ode23s) on :func:`rates`, J = blockdiag(blocks) + F c^T its Jacobian at y."""
    g = dt * ROS_D
    inverse, v, denominator = structured_solver(blocks, F, c, g)
    F0 = rates(y, inv, P)
    k1 = structured_apply(inverse, v, denominator, c, g, F0)
    F1 = rates(y + 0.5 * dt * k1, inv, P)
    k2 = structured_apply(inverse, v, denominator, c, g, F1 - k1) + k1
    y1 = y + dt * k2
    F2 = rates(y1, inv, P)
    k3 = structured_apply(inverse, v, denominator, c, g, F2 - ROS_E32 * (k2 - F1) - 2.0 * (k1 - F0))
    err = dt / 6.0 * (k1 - 2.0 * k2 + k3)
    return y1, norm(err, y, y1, rtol)
