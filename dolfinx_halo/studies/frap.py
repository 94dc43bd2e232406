"""Fluorescence recovery after photobleaching (FRAP) of a region of a radial steady state.

At T = 0 the fluorescence of the material in the shell R1 <= R <= R2 (droplet radii; R1 = 0: a
central spot) is bleached. The actin is untouched, so V and A stay steady, and the dark
(bleached) density G obeys the transport of A without its sources,

    dG/dT + div(V G) = -Gamma G,   G = 0 where actin assembles,

so the dark mass of every material element decays as exp(-Gamma T) (bulk and boundary
assembly add bright material only) while the element moves with the flow, X' = V(X). The
flow map keeps the order of radii, so the region's own material still inside it at T is the
one from a(T) = max(R1, X_-T(R1)) to b(T) = min(R2, X_-T(R2)) (X_-T(R) the foot at T = 0 of the
characteristic through R at T; material that entered at the boundary after the bleach is
bright). The recovery, 0 just after the bleach and 1 before it (the usual full-scale
normalisation, which the bleach depth drops out of), is

    F(T) = 1 - exp(-Gamma T) m(a(T), b(T)) / m(R1, R2),   m(a, b) = int_a^b A R^(d-1) dR.

Where the flow is inward all through a central spot nothing leaves it: F = 1 - exp(-Gamma T),
the turnover alone. A shell also empties inward through its inner edge. docs/numerics.md, "FRAP".
"""

import numpy as np
from scipy.optimize import brentq

#: the relative step of the directional differences that give the recovery's sensitivities
STEP = 1e-6


def feet(R_V, V, R0: float, times) -> np.ndarray:
    """X_-T(R0) at each of ``times`` (>= 0): the characteristic dX/dT = V(X) of the steady V
    (values at R_V, linear between them) followed backward from R0, in closed form: on a piece
    where the backward speed w = -V is linear, w(X(s)) = w(p) exp(w' s), so the time across
    it is ln(w(q) / w(p)) / w' and a zero of w (a stagnation point) is never reached. Past the
    boundary (R = 1: material that entered after T = 0) the foot is 1."""
    order = np.argsort(R_V)
    x, w = np.asarray(R_V, float)[order], -np.asarray(V, float)[order]
    times = np.asarray(times, float)
    if R0 >= 1.0:
        return np.ones_like(times)
    w0 = float(np.interp(R0, x, w))
    if w0 == 0.0:
        return np.full_like(times, float(R0))
    if w0 < 0:  # backward inward: the mirror image moves outward
        return -_outward(-x[::-1], -w[::-1], -float(R0), times, -x[0])
    return np.minimum(_outward(x, w, float(R0), times, 1.0), 1.0)


def _outward(x, w, X0: float, times, end: float) -> np.ndarray:
    """Positions at ``times`` of dX/ds = w(X) > 0 from X0 (x increasing, w linear between),
    ``end`` past the last piece (the boundary)."""
    k = int(np.clip(np.searchsorted(x, X0, side="right") - 1, 0, len(x) - 2))
    p = np.concatenate([[X0], x[k + 1:]])  # the starts of the pieces crossed
    wp = np.concatenate([[np.interp(X0, x, w)], w[k + 1:]])
    q, wq = p[1:], wp[1:]
    slope = (wq - wp[:-1]) / (q - p[:-1])
    with np.errstate(divide="ignore", invalid="ignore"):
        across = np.where(wq <= 0, np.inf, np.where(np.abs(slope) * (q - p[:-1]) < 1e-12 * wp[:-1],
                                                    (q - p[:-1]) / wp[:-1], np.log(wq / wp[:-1]) / slope))
    reached = np.concatenate([[0.0], np.cumsum(across)])  # the time each piece's start is reached
    piece = np.searchsorted(reached, times, side="right") - 1
    X = np.full(len(times), end)
    inside = piece < len(across)
    j = piece[inside]
    rest, w_start, b = times[inside] - reached[j], wp[j], slope[j]
    with np.errstate(over="ignore", invalid="ignore"):
        grown = np.where(np.abs(b * rest) < 1e-8, w_start * rest * (1.0 + 0.5 * b * rest),
                         w_start * np.expm1(b * rest) / np.where(b == 0, 1.0, b))
    X[inside] = np.minimum(p[j] + grown, q[j])
    return X


def mass_between(R, A, a, b, d: int) -> np.ndarray:
    """m(a, b) = int_a^b A R^(d-1) dR of the P1 density (values A at the nodes R), exact (a
    three-point Gauss rule on each piece)."""
    order = np.argsort(R)
    x, y = np.asarray(R, float)[order], np.asarray(A, float)[order]
    g, w = np.polynomial.legendre.leggauss(3)

    def piece(lo, hi) -> np.ndarray:  # int over [lo, hi], A linear there
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        return half * sum(wk * np.interp(mid + gk * half, x, y) * (mid + gk * half) ** (d - 1) for gk, wk in zip(g, w))
    total = np.concatenate([[0.0], np.cumsum(piece(x[:-1], x[1:]))])

    def upto(s) -> np.ndarray:
        s = np.clip(np.atleast_1d(np.asarray(s, float)), x[0], x[-1])
        j = np.clip(np.searchsorted(x, s) - 1, 0, len(x) - 2)
        return total[j] + piece(x[j], s)
    return upto(b) - upto(a)


def recovery(R, A, R_V, V, d: int, Gamma: float, region, times) -> np.ndarray:
    """F(T) at ``times`` (the module docstring) of the steady state (A at the nodes R, V at
    R_V) in dimension ``d`` after the bleach of ``region`` = (R1, R2)."""
    R1, R2 = (float(r) for r in region)
    times = np.asarray(times, float)
    a = np.maximum(R1, feet(R_V, V, R1, times)) if R1 > 0 else np.zeros_like(times)
    b = np.minimum(R2, feet(R_V, V, R2, times))
    kept = np.where(b > a, mass_between(R, A, a, np.maximum(a, b), d), 0.0)
    return 1.0 - np.exp(-Gamma * times) * kept / mass_between(R, A, R1, R2, d)[0]


def recovery_derivative(R, A, dA, R_V, V, dV, d: int, Gamma: float, dGamma: float, region, times) -> np.ndarray:
    """The derivative of F along the state's change (dA, dV) and Gamma's (dGamma): a central
    difference of STEP (F depends smoothly on the state; its own error ~ STEP^2)."""
    h = STEP

    def at(s) -> np.ndarray:
        return recovery(R, A + s * dA, R_V, V + s * dV, d, Gamma + s * dGamma, region, times)
    return (at(h) - at(-h)) / (2.0 * h)


def half_time(R, A, R_V, V, d: int, Gamma: float, region, T_max: float) -> float | None:
    """The time the recovery reaches 1/2 (a root of F - 1/2 to 1e-12, bracketed on 64 samples up
    to ``T_max``), None where it does not by then."""
    samples = np.linspace(0.0, T_max, 65)
    F = recovery(R, A, R_V, V, d, Gamma, region, samples)
    above = np.flatnonzero(F >= 0.5)
    if not len(above) or above[0] == 0:
        return None if not len(above) else 0.0
    k = int(above[0])

    def f(T) -> float:
        return float(recovery(R, A, R_V, V, d, Gamma, region, [T])[0]) - 0.5
    return float(brentq(f, samples[k - 1], samples[k], xtol=1e-12, rtol=1e-12))
