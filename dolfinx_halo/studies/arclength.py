"""Pseudo-arclength continuation of a curve g(x) = 0 in a plane box.

x = (x0, x1) are the continuation coordinates (dolfinx_halo.studies.boundaries
uses ln Gamma, ln V0), g a scalar whose evaluation may fail (None). From a
point on the curve and its unit tangent t, each step predicts y = x + h t and
corrects on the line through y normal to t (the arclength condition
t . (x - y) = 0) by secant iterations on g; the tangent is then the secant of
the last two points. The step h grows by GROW after an easy correction and is
halved after a hard or failed one (down to h_min, where the curve is lost).
The curve ends where it leaves the box (its last point corrected on the box's
edge), closes on its start, or is lost.
"""

from dataclasses import dataclass, field
from typing import Any

import numpy as np

#: secant iterations per correction, at most; an easy one takes no more than EASY and moves
#: less than a fifth of the step, and the step then grows by GROW
MAX_ITERATIONS, EASY, GROW = 10, 6, 1.5


@dataclass
class Curve:
    points: list = field(default_factory=list)  # x on the curve, in order
    ends: list = field(default_factory=list)  # how each direction ended: 'edge', 'closed', 'lost'


def secant_root(f, s0, s1, tol=1e-8, ftol=1e-10, max_iterations=MAX_ITERATIONS) -> tuple[float | None, int]:
    """A root of the scalar f near s0, s1 by secant steps: converged when a step is below
    ``tol`` or |f| below ``ftol`` (f's own noise: a solve's tolerance); (None, k) if f fails
    or it does not converge; returns (s, iterations)."""
    f0, f1 = f(s0), f(s1)
    for k in range(max_iterations):
        if f0 is None or f1 is None:
            return None, k
        if abs(f1) < ftol:
            return s1, k
        if f1 == f0:
            return None, k
        s2 = s1 - f1 * (s1 - s0) / (f1 - f0)
        if abs(s2 - s1) < tol:
            return s2, k + 1
        s0, f0, s1, f1 = s1, f1, s2, f(s2)
    return None, max_iterations


def bisect(g, a, b, ga, gb, tol=1e-9) -> np.ndarray | None:
    """A root of g on the segment [a, b] (g(a), g(b) of opposite signs): the Illinois
    false-position method, robust and superlinear; None if an evaluation fails."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    for _ in range(100):
        s = ga / (ga - gb)
        x = a + s * (b - a)
        gx = g(x)
        if gx is None:
            return None
        if gx == 0.0 or np.linalg.norm(b - a) * min(s, 1 - s) < tol:
            return x
        if np.sign(gx) == np.sign(gb):
            b, gb, ga = x, gx, ga / 2.0
        else:
            a, ga, gb = x, gx, gb / 2.0
        if np.linalg.norm(b - a) < tol:
            return a + ga / (ga - gb) * (b - a)
    return None


def inside(x, box) -> bool:
    (lo0, hi0), (lo1, hi1) = box
    return lo0 <= x[0] <= hi0 and lo1 <= x[1] <= hi1


def trace(g, x0, t0, box, h0, h_min, h_max, tol=1e-8, max_points=400) -> Curve:
    """The curve g = 0 through x0 (tangent t0), followed both ways to the box's edges."""
    curve = Curve()

    def G(x) -> float | None:
        return g(np.asarray(x, float))

    halves = []
    for direction in (1.0, -1.0):
        x, t, h = np.asarray(x0, float), direction * np.asarray(t0, float), h0
        t = t / np.linalg.norm(t)
        path: list[np.ndarray] = []
        end = "lost"
        s: Any  # None only where there is no new point
        while len(path) < max_points:
            y = x + h * t
            new, s, iterations = _correct(G, y, t, h, tol) if inside(y, box) else (None, None, 0)
            beyond = y if not inside(y, box) else (new if new is not None and not inside(new, box) else None)
            if beyond is not None:
                edge = _on_edge(G, x, beyond, box, tol)
                if edge is not None:
                    path.append(edge)
                    end = "edge"
                    break
            if new is None or beyond is not None:
                h /= 2.0
                if h < h_min:
                    break
                continue
            t = (new - x) / np.linalg.norm(new - x)
            x = new
            path.append(x)
            if len(path) > 3 and np.linalg.norm(x - np.asarray(x0)) < 0.5 * h:
                end = "closed"
                break
            if iterations <= EASY and abs(s) < 0.2 * h:
                h = min(GROW * h, h_max)
        halves.append(path)
        curve.ends.append(end)
        if end == "closed":
            break
    back = halves[1][::-1] if len(halves) > 1 else []
    points = back + [np.asarray(x0, float)] + halves[0]
    curve.points = [p for k, p in enumerate(points) if k == 0 or np.linalg.norm(p - points[k - 1]) > 1e-7]
    return curve


def _correct(G, y, t, h, tol):
    """The point of g = 0 on the line through y normal to t (the arclength condition), its
    offset s and the secant iterations; (None, s, k) if that fails or moves over half a step."""
    n = np.array([-t[1], t[0]])
    s, iterations = secant_root(lambda s: G(y + s * n), 0.0, 0.05 * h, tol=tol)
    if s is None or abs(s) > 0.5 * h:
        return None, s, iterations
    return y + s * n, s, iterations


def _on_edge(G, x, y, box, tol):
    """Where the curve from x (inside) toward y (outside) meets the box: the root of g on
    the box edge the segment x-y crosses, bracketed around the crossing; None if none."""
    (lo0, hi0), (lo1, hi1) = box
    d = y - x
    hits = []
    for k, (lo, hi) in enumerate(box):
        for bound in (lo, hi):
            if d[k] != 0.0:
                s = (bound - x[k]) / d[k]
                if 0.0 <= s <= 1.0:
                    hits.append((s, k, bound))
    if not hits:
        return None
    s, k, bound = min(hits)
    crossing = x + s * d
    other = 1 - k
    lo, hi = box[other]
    span = max(np.linalg.norm(d), 1e-6)

    def along(u) -> np.ndarray:
        p = crossing.copy()
        p[other] = u
        return p

    a, b = max(lo, crossing[other] - span), min(hi, crossing[other] + span)
    ga, gb = G(along(a)), G(along(b))
    if ga is None or gb is None or np.sign(ga) == np.sign(gb):
        return None
    root = bisect(lambda p: G(p), along(a), along(b), ga, gb, tol)
    return None if root is None else np.asarray(root, float)


def crosses(points, a, b) -> bool:
    """Whether the polyline ``points`` crosses the segment a-b."""
    a, b = np.asarray(a), np.asarray(b)
    for p, q in zip(points[:-1], points[1:]):
        d1, d2 = q - p, b - a
        den = d1[0] * d2[1] - d1[1] * d2[0]
        if den == 0.0:
            continue
        w = a - p
        s = (w[0] * d2[1] - w[1] * d2[0]) / den
        u = (w[0] * d1[1] - w[1] * d1[0]) / den
        if -1e-9 <= s <= 1 + 1e-9 and -1e-9 <= u <= 1 + 1e-9:
            return True
    return False


def tangent(g, x, step=1e-5) -> np.ndarray | None:
    """The unit tangent of g = 0 at its root x: normal to grad g (forward differences)."""
    g0 = g(x)
    values = [g(x + step * e) for e in np.eye(2)]
    if g0 is None or None in values:
        return None
    grad = (np.array(values) - g0) / step
    return np.array([-grad[1], grad[0]]) / np.linalg.norm(grad)
