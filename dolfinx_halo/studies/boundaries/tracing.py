"""The curves: the coarse map of the box, the grid segments where a test function changes sign,
and each curve traced by pseudo-arclength from its root, every point confirmed by two solves
across it."""

from typing import Any

import numpy as np
from mpi4py import MPI

from ...schedule import map_jobs
from ..arclength import bisect, tangent, trace
from .classes import settled_value, side_class

#: relative offset of the two confirming solves across a curve
CONFIRM = 1e-3
#: arclength steps in ln units
H0, H_MIN, H_MAX = 0.1, 1e-3, 0.4




def coarse_map(solver, box, n, comm=MPI.COMM_SELF) -> tuple[dict[tuple[int, int], Any], np.ndarray, np.ndarray]:
    """facts on the n x n grid of the box (log spaced), on every rank, each with its state
    ('seed', radial columns; None where no steady state was found): each row (one Gamma, V0
    rising, continued from the uniform start) one job of the scheduler."""
    lg = np.linspace(*np.log(box[0]), n)  # type: ignore[call-overload]  # (*Any: numpy's overloads)
    lv = np.linspace(*np.log(box[1]), n)  # type: ignore[call-overload]

    def row(i) -> dict[tuple[int, int], dict[str, Any] | None]:
        solver.seed()
        return {(i, j): node(solver, (lg[i], lv[j])) for j in range(n)}
    out = {}
    for part in map_jobs(row, range(n), comm):
        out.update(part)
    return out, lg, lv


def node(solver, x) -> dict[str, Any] | None:
    """solver.facts(x) with stability, and its state as 'seed'."""
    facts = solver.facts(x, stability=True)
    return None if facts is None else {**facts, "seed": (x, solver.state_columns())}


#: a grid segment along which a test function changes sign: (a, b, g(a), g(b), the two nodes' seeds)
Bracket = tuple[tuple[float, float], tuple[float, float], float, float, tuple[Any, Any]]


def brackets(grid, lg, lv, test) -> list[Bracket]:
    """Grid segments (a, b, g(a), g(b), the two nodes' seeds) along which ``test`` changes sign."""
    n = len(lg)
    found = []
    for i in range(n):
        for j in range(n):
            for di, dj in ((1, 0), (0, 1)):
                k, l = i + di, j + dj
                if k >= n or l >= n or grid.get((i, j)) is None or grid.get((k, l)) is None:
                    continue
                ga, gb = settled_value(grid[(i, j)], test), settled_value(grid[(k, l)], test)
                if ga is not None and gb is not None and np.sign(ga) != np.sign(gb):
                    found.append(((lg[i], lv[j]), (lg[k], lv[l]), ga, gb,
                                  (grid[(i, j)]["seed"], grid[(k, l)]["seed"])))
    return found


def trace_boundary(solver, test, bracket, box) -> dict[str, Any] | None:
    """The curve of ``test`` = 0 through the root on ``bracket``: its points (ln units),
    how its two ends ended, and a row of facts per point, confirmed across the curve (its
    state as 'seed'). The job starts from the bracket's two states."""
    a, b, ga, gb, seeds = bracket
    solver.seed(seeds)
    g = solver.g(test)
    root = bisect(g, a, b, ga, gb)
    if root is None:
        return None
    direction = tangent(g, root)
    if direction is None:
        return None
    lbox = tuple(tuple(np.log(side)) for side in box)
    curve = trace(g, root, direction, lbox, H0, H_MIN, H_MAX)
    pts = np.array(curve.points)
    rows = []
    for k, x in enumerate(pts):
        t = pts[min(k + 1, len(pts) - 1)] - pts[max(k - 1, 0)]
        n = np.array([-t[1], t[0]]) / max(float(np.linalg.norm(t)), 1e-300)
        sides = [solver.facts(x + sgn * CONFIRM * n, stability=test == "growth") for sgn in (-1.0, 1.0)]
        here = solver.facts(x, stability=True)
        if here is None:
            continue
        classes = [side_class(f, test) for f in sides]
        rows.append({**here, "seed": (x, solver.state_columns()), "test": test,
                     "normal_Gamma": float(n[0]), "normal_V0": float(n[1]),
                     "class_minus": classes[0], "class_plus": classes[1],
                     "confirmed": classes[0] != classes[1] and not {"no steady state", "stability unsettled"} & set(classes),
                     "boundary": "/".join(sorted(set(classes)))})
    return {"points": pts, "ends": curve.ends, "rows": rows}
