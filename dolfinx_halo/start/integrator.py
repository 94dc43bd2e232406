"""Dormand-Prince 5(4): one explicit step with its embedded error estimate."""

from typing import Callable

import numpy as np

_A: list[list[float]] = [[], [1 / 5], [3 / 40, 9 / 40], [44 / 45, -56 / 15, 32 / 9],
      [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729],
      [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
      [35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84]]
_E = np.array([71 / 57600, 0.0, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40])


def dp54_step(f, y: np.ndarray, dt: float, rtol: float) -> tuple[np.ndarray, float]:
    """(y after dt, the error norm): RMS of the embedded error over rtol (|y| + 1e-3);
    a step is accepted at a norm <= 1."""
    ks: list[np.ndarray] = []
    for i in range(7):
        ks.append(f(y + dt * sum(c * k for c, k in zip(_A[i], ks)) if i else y))
    y5 = y + dt * sum(c * k for c, k in zip(_A[6], ks))
    err = dt * sum(c * k for c, k in zip(_E, ks))
    return y5, _norm(err, y, y5, rtol)


def _norm(err, y, y_new, rtol: float) -> float:
    """RMS of err over rtol (|y| + 1e-3); inf (a rejected step) where it overflows."""
    with np.errstate(over="ignore", invalid="ignore"):
        scale = rtol * (np.maximum(np.abs(y), np.abs(y_new)) + 1e-3)
        return float(np.sqrt(np.mean((err / scale) ** 2)))


def next_step(dt: float, err: float) -> float:
    """The step after one of error norm ``err`` (order 5: the usual 0.9 err^-1/5, at most 5 x)."""
    return dt * min(5.0, 0.9 * max(err, 1e-10) ** -0.2)


def retry_step(dt: float, err: float) -> float:
    """The step to retry with after a rejected one (at least a fifth of it)."""
    return dt * max(0.2, 0.9 * (err if np.isfinite(err) else 1e6) ** -0.2)


#: Shampine and Reichelt's modified Rosenbrock triple (MATLAB's ode23s): L-stable, order 2
#: with an order-3 error estimate, one Jacobian and one matrix I - dt D J per step
_D, _E32 = 1.0 / (2.0 + np.sqrt(2.0)), 6.0 + np.sqrt(2.0)


def rosenbrock23_step(f, y: np.ndarray, dt: float, rtol: float, solver) -> tuple[np.ndarray, float]:
    """(y after dt, the error norm) of one ode23s step of y' = f(y); ``solver(gamma)`` returns
    the solve z = (I - gamma J)^-1 r (J the Jacobian at y) for gamma = dt d."""
    solve = solver(dt * _D)
    F0 = f(y)
    k1 = solve(F0)
    F1 = f(y + 0.5 * dt * k1)
    k2 = solve(F1 - k1) + k1
    y1 = y + dt * k2
    F2 = f(y1)
    k3 = solve(F2 - _E32 * (k2 - F1) - 2.0 * (k1 - F0))
    err = dt / 6.0 * (k1 - 2.0 * k2 + k3)
    return y1, _norm(err, y, y1, rtol)


def next_step_order2(dt: float, err: float) -> float:
    """The step after an ode23s step of error norm ``err`` (its estimate is O(dt^3))."""
    return dt * min(5.0, 0.9 * max(err, 1e-10) ** (-1.0 / 3.0))


def structured_solver(blocks: np.ndarray, F: np.ndarray,
                      c: np.ndarray) -> Callable[[float], Callable[[np.ndarray], np.ndarray]]:
    """``solver(gamma)`` for J = blockdiag(blocks) + F c^T (blocks (n, 3, 3) acting on the
    layout y = (x_1..x_n, a_1..a_n, b_1..b_n)): the 3 x 3 solves and Sherman-Morrison."""
    n = blocks.shape[0]

    def per_cell(v) -> np.ndarray:
        return v.reshape(3, n).T[:, :, None]

    def solver(gamma) -> Callable[[np.ndarray], np.ndarray]:
        inverse = np.linalg.inv(np.eye(3)[None] - gamma * blocks)  # (once: four solves a step)

        def block_solve(r) -> np.ndarray:
            return np.einsum("nij,njk->nik", inverse, per_cell(r))[:, :, 0].T.reshape(-1)
        v = block_solve(F)
        denominator = 1.0 - gamma * float(c @ v)

        def solve(r) -> np.ndarray:
            u = block_solve(r)
            return u + gamma * v * (float(c @ u) / denominator)
        return solve
    return solver
