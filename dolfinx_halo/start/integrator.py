"""What the march's two steps are built from, compiled (numba): the Dormand-Prince 5(4) table,
the error norm, the step controllers, and the structured solve of the Rosenbrock triple's
linear systems (3 x 3 blocks coupled through C, a rank-one term). The steps themselves
(``dp54``, ``rosenbrock23``) are written on the cell laws in :mod:`.laws`."""

import numpy as np
from numba import njit

#: compiled once and cached beside the source; numpy's arithmetic (inf and nan, no exceptions)
jit = njit(cache=True, error_model="numpy")

#: the stages' coefficients, row i (stage i) at 7 i .. 7 i + 6 (row 6 is also the order-5
#: weights), and the embedded error's weights (tuples: constants of the compiled code)
_ROWS: list[list[float]] = [[], [1 / 5], [3 / 40, 9 / 40], [44 / 45, -56 / 15, 32 / 9],
         [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729],
         [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
         [35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84]]
DP_A = tuple(float(row[j]) if j < len(row) else 0.0 for row in _ROWS for j in range(7))
DP_E = (71 / 57600, 0.0, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40)


@jit
def norm(err, y, y_new, rtol: float) -> float:
    """RMS of err over rtol (|y| + 1e-3); inf (a rejected step) where it overflows."""
    total = 0.0
    for i in range(len(y)):
        total += (err[i] / (rtol * (max(abs(y[i]), abs(y_new[i])) + 1e-3))) ** 2
    norm = np.sqrt(total / len(y))
    return norm if np.isfinite(norm) else np.inf


def next_step(dt: float, err: float) -> float:
    """The step after one of error norm ``err`` (order 5: the usual 0.9 err^-1/5, at most 5 x)."""
    return dt * min(5.0, 0.9 * max(err, 1e-10) ** -0.2)


def retry_step(dt: float, err: float) -> float:
    """The step to retry with after a rejected one (at least a fifth of it)."""
    return dt * max(0.2, 0.9 * (err if np.isfinite(err) else 1e6) ** -0.2)


#: Shampine and Reichelt's modified Rosenbrock triple (MATLAB's ode23s): L-stable, order 2
#: with an order-3 error estimate, one Jacobian and one matrix I - dt D J per step
ROS_D, ROS_E32 = 1.0 / (2.0 + 2.0 ** 0.5), 6.0 + 2.0 ** 0.5


def next_step_order2(dt: float, err: float) -> float:
    """The step after an ode23s step of error norm ``err`` (its estimate is O(dt^3))."""
    return dt * min(5.0, 0.9 * max(err, 1e-10) ** (-1.0 / 3.0))


@jit
def structured_solver(blocks, F, c, gamma) -> tuple[np.ndarray, np.ndarray, float]:
    """The pieces of z = (I - gamma J)^-1 r for J = blockdiag(blocks) + F c^T (blocks
    (n, 3, 3) acting on the layout y = (x_1..x_n, a_1..a_n, b_1..b_n)): the blocks'
    inverses, v = (I - gamma blockdiag)^-1 F and Sherman-Morrison's denominator
    (:func:`structured_solve` applies them)."""
    n = blocks.shape[0]
    inverse = np.empty((n, 3, 3))
    for i in range(n):
        inverse[i] = np.linalg.inv(np.eye(3) - gamma * blocks[i])
    v = _block_solve(inverse, F)
    return inverse, v, 1.0 - gamma * np.dot(c, v)


@jit
def _block_solve(inverse, r) -> np.ndarray:
    n = inverse.shape[0]
    z = np.empty(3 * n)
    for i in range(n):
        for p in range(3):
            z[p * n + i] = inverse[i, p, 0] * r[i] + inverse[i, p, 1] * r[n + i] + inverse[i, p, 2] * r[2 * n + i]
    return z


@jit
def structured_apply(inverse, v, denominator, c, gamma, r) -> np.ndarray:
    u = _block_solve(inverse, r)
    return u + gamma * v * (np.dot(c, u) / denominator)


@jit
def structured_solve(blocks, F, c, gamma, r) -> np.ndarray:
    """z = (I - gamma J)^-1 r, J = blockdiag(blocks) + F c^T: the 3 x 3 solves and
    Sherman-Morrison."""
    inverse, v, denominator = structured_solver(blocks, F, c, gamma)
    return structured_apply(inverse, v, denominator, c, gamma, r)


@jit
def rate_bounds(blocks, x, a, b) -> np.ndarray:
    """Per cell a bound of its block's spectral radius: the smaller of ||J||_inf and
    ||D^-1 J D||_inf, D = diag(|x|, |a|, |b|) (any diagonal D gives one); inf where not finite."""
    n = blocks.shape[0]
    out = np.empty(n)
    for i in range(n):
        y = (abs(x[i]) + 1e-300, abs(a[i]) + 1e-300, abs(b[i]) + 1e-300)
        plain, scaled = 0.0, 0.0
        for r in range(3):
            row, row_scaled = 0.0, 0.0
            for c in range(3):
                v = abs(blocks[i, r, c])
                row += v
                row_scaled += v * y[c] / y[r]
            plain, scaled = max(plain, row), max(scaled, row_scaled)
        bound = min(plain, scaled)
        out[i] = bound if np.isfinite(bound) else np.inf
    return out
