"""Dormand-Prince 5(4): one explicit step with its embedded error estimate."""

import numpy as np

_A = [[], [1 / 5], [3 / 40, 9 / 40], [44 / 45, -56 / 15, 32 / 9],
      [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729],
      [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
      [35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84]]
_E = np.array([71 / 57600, 0.0, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40])


def dp54_step(f, y: np.ndarray, dt: float, rtol: float):
    """(y after dt, the error norm): RMS of the embedded error over rtol (|y| + 1e-3);
    a step is accepted at a norm <= 1."""
    ks = []
    for i in range(7):
        ks.append(f(y + dt * sum(c * k for c, k in zip(_A[i], ks)) if i else y))
    y5 = y + dt * sum(c * k for c, k in zip(_A[6], ks))
    err = dt * sum(c * k for c, k in zip(_E, ks))
    scale = rtol * (np.maximum(np.abs(y), np.abs(y5)) + 1e-3)
    return y5, float(np.sqrt(np.mean((err / scale) ** 2)))


def next_step(dt: float, err: float) -> float:
    """The step after one of error norm ``err`` (order 5: the usual 0.9 err^-1/5, at most 5 x)."""
    return dt * min(5.0, 0.9 * max(err, 1e-10) ** -0.2)


def retry_step(dt: float, err: float) -> float:
    """The step to retry with after a rejected one (at least a fifth of it)."""
    return dt * max(0.2, 0.9 * (err if np.isfinite(err) else 1e6) ** -0.2)
