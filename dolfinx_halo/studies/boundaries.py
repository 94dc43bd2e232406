"""Phase boundaries in (Gamma, V0) traced as curves.

A radial steady state's class comes from two test functions, each a smooth
function of the state:

* centre:  g_c = 1 - d kappa / Gamma, kappa = -dV/dR at the centre. Near the
  stagnation point A ~ r^p with p = Gamma / kappa - d (dolfinx_halo.centre):
  g_c < 0 (p < 0) is a singular density maximum at the centre; with B = 0 and
  p > 0, A(0) = 0 and the maximum is off the centre.
* edge:    g_e = dA/dR at R = 1 (A(1) = 1), from the quartic through the last
  five nodes: g_e > 0 is the maximum at the edge.

Both are Richardson-extrapolated from N and 2N cells. class = centre if g_c < 0,
else edge if g_e > 0, else shell. A third, growth: the leading growth rate
(dolfinx_halo.solvers.stability), zero at a fold or a Hopf point, used only where
N and 2N cells agree on it. Each boundary is
the zero set of one test function, i.e. the solutions (w, Gamma, V0) of the
augmented system F(w; Gamma, V0) = 0, g(w) = 0, traced by pseudo-arclength
continuation in (ln Gamma, ln V0) (dolfinx_halo.studies.arclength); the state
w is eliminated by solving F = 0 by Newton (continued from the nearest state
found) at every parameter iterate. Curves start from roots found by bisection
along the lines of a coarse grid where a test function changes sign. Every
point is confirmed by two Newton solves at +-CONFIRM (relative) across the
curve, whose classes must differ; its state's facts (peak, leading growth
rate) are written with it.
"""

import math
import os
import time
from dataclasses import replace
from typing import Any, Callable

import numpy as np
from mpi4py import MPI

from ..centre import centre_report, resolved_peak
from ..case import Case
from ..driver.result import stability_facts
from ..io import progress
from ..io.files import as_float, write_csv, write_json
from ..model import Model
from ..parameters import Parameters
from ..schedule import map_jobs
from ..simulation import run
from .solved import Solved
from .arclength import bisect, crosses, secant_root, tangent, trace

TESTS = ("centre", "edge", "growth")
#: relative offset of the two confirming solves across a curve
CONFIRM = 1e-3
#: growth rates at N and 2N cells agree when they differ by at most this of max(1, |rate|)
SETTLED = 0.1
#: the continuation box (Gamma, V0) and the coarse grid's points per axis
BOX = ((0.1, 10.0), (0.03, 10.0))
GRID = 8
#: arclength steps in ln units
H0, H_MIN, H_MAX = 0.1, 1e-3, 0.4


def test_functions(profile, params, d) -> tuple[float, float]:
    """(g_centre, g_edge) of a radial steady state's profile {r, A, e, V}."""
    r, A, V = profile["r"], profile["A"], profile["V"]
    i = int(np.argmax(r > 0))
    kappa = -V[i] / r[i]
    g_centre = 1.0 - d * kappa / params.Gamma
    c = np.polyfit(r[-5:] - 1.0, A[-5:], 4)
    return g_centre, float(c[3])


def state_class(g_centre, g_edge) -> str:
    return "centre" if g_centre < 0 else ("edge" if g_edge > 0 else "shell")


class Solver:
    """Steady states of one radial geometry on one rank's Models, each continued from the
    nearest state found so far; ``facts(x)`` at x = (ln Gamma, ln V0). The test functions
    are Richardson-extrapolated from ``cells`` and 2 ``cells`` (both second order:
    g = g_2N + (g_2N - g_N) / 3); the other facts are the finer state's."""

    def __init__(self, geometry, cells, base):
        self.geometry, self.base, self.cells = geometry, base, cells
        self.models = [Model(geometry, base, n, comm=MPI.COMM_SELF) for n in (cells, 2 * cells)]
        self.found = [Solved(), Solved()]  # per Model
        self.solves = 0

    def params(self, x) -> Parameters:
        return replace(self.base, Gamma=float(math.exp(x[0])), V0=float(math.exp(x[1])))

    def _solve(self, k, p, stability):
        model = self.models[k]
        self.solves += 1
        starts = self.found[k].nearest(p, 3)
        case = Case(geometry=self.geometry.name, mesh=self.geometry.mesh_kind, cells=model.cells, steady=True,
                    params=p, stability=stability, refine="off", diagnose=False,
                    from_start=False)
        with progress.silenced():
            result = run(case, comm=MPI.COMM_SELF, log=lambda *a, **k: None, model=model, starts=starts)
        if not result.steady:
            return None, result
        self.found[k].add(p, model.snapshot())
        return result.profile, result

    def facts(self, x, stability=False) -> dict[str, Any] | None:
        p = self.params(x)
        coarse, rough = self._solve(0, p, stability)
        result: Any  # not None where profile is not
        profile, result = self._solve(1, p, stability) if coarse is not None else (None, None)
        if profile is None:
            return None
        d = self.geometry.dim
        g_c, g_e = (fine + (fine - rough) / 3.0 for fine, rough in
                    zip(test_functions(profile, p, d), test_functions(coarse, p, d)))
        centre = centre_report(profile, p, d)
        peak_A, peak_r = resolved_peak(profile, centre)
        _, growth, oscillatory = stability_facts(result.stability)
        _, growth_coarse, _ = stability_facts(rough.stability)
        return {"Gamma": p.Gamma, "V0": p.V0, "centre": g_c, "edge": g_e, "class": state_class(g_c, g_e),
                "peak_A": peak_A, "peak_r": peak_r, "kappa": centre["kappa"],
                "growth": as_float(growth), "growth_coarse": as_float(growth_coarse),
                "oscillatory": bool(oscillatory), "cells": self.cells}

    def g(self, test) -> Callable[[Any], float | None]:
        def value(x) -> float | None:
            f = self.facts(x, stability=test == "growth")
            return None if f is None else _value(f, test)
        return value


def _value(facts, test):
    """A test function's value; the growth rate only where N and 2N cells agree on it (in sign,
    and to SETTLED of max(1, |rate|)): the rates of a graded state come from a uniform mesh,
    and can depend on it (alpha 0.1, Gamma 10, V0 1.9 on 2 ranks: 0.61 and 28.6)."""
    if test != "growth":
        return facts[test]
    g, rough = facts["growth"], facts["growth_coarse"]
    settled = (np.isfinite(g) and np.isfinite(rough) and np.sign(g) == np.sign(rough)
               and abs(g - rough) <= SETTLED * max(1.0, abs(g), abs(rough)))
    return g if settled else None


def side_class(facts, test) -> str:
    """What a confirming solve reads: the class, or for the growth rate its sign."""
    if facts is None or (test == "growth" and _value(facts, test) is None):
        return "no steady state" if facts is None else "stability unsettled"
    if test == "growth":
        return "unstable" + (" (oscillatory)" if facts["oscillatory"] else "") if facts["growth"] > 0 else "stable"
    return facts["class"]


def coarse_map(solver, box, n, comm=MPI.COMM_SELF) -> tuple[dict[tuple[int, int], Any], np.ndarray, np.ndarray]:
    """facts on the n x n grid of the box (log spaced), on every rank: each row (one Gamma,
    V0 rising) one job of the scheduler."""
    lg = np.linspace(*np.log(box[0]), n)  # type: ignore[call-overload]  # (*Any: numpy's overloads)
    lv = np.linspace(*np.log(box[1]), n)  # type: ignore[call-overload]

    def row(i) -> dict[tuple[int, int], dict[str, Any] | None]:
        return {(i, j): solver.facts((lg[i], lv[j]), stability=True) for j in range(n)}
    out = {}
    for part in map_jobs(row, range(n), comm):
        out.update(part)
    return out, lg, lv


def brackets(grid, lg, lv, test) -> list[tuple[tuple[float, float], tuple[float, float], float, float]]:
    """Grid segments (a, b, g(a), g(b)) along which ``test`` changes sign."""
    n = len(lg)
    found = []
    for i in range(n):
        for j in range(n):
            for di, dj in ((1, 0), (0, 1)):
                k, l = i + di, j + dj
                if k >= n or l >= n or grid.get((i, j)) is None or grid.get((k, l)) is None:
                    continue
                ga, gb = _value(grid[(i, j)], test), _value(grid[(k, l)], test)
                if ga is not None and gb is not None and np.sign(ga) != np.sign(gb):
                    found.append(((lg[i], lv[j]), (lg[k], lv[l]), ga, gb))
    return found


def trace_boundary(solver, test, bracket, box) -> dict[str, Any] | None:
    """The curve of ``test`` = 0 through the root on ``bracket``: its points (ln units),
    how its two ends ended, and a row of facts per point, confirmed across the curve."""
    a, b, ga, gb = bracket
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
        rows.append({**here, "test": test, "normal_Gamma": float(n[0]), "normal_V0": float(n[1]),
                     "class_minus": classes[0], "class_plus": classes[1],
                     "confirmed": classes[0] != classes[1] and not {"no steady state", "stability unsettled"} & set(classes),
                     "boundary": "/".join(sorted(set(classes)))})
    return {"points": pts, "ends": curve.ends, "rows": rows}


def run_boundaries(geometry, cells, base, out, box=BOX, n=GRID, finer=None, comm=MPI.COMM_WORLD,
                   log=print) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """Trace every boundary of one alpha (``base``'s) in the box; write boundaries.csv,
    summary.json and boundaries.png into ``out``; return (summary, rows). ``finer``: the
    cells on which every point is located again (summary 'convergence')."""
    wall0 = time.perf_counter()
    solver = Solver(geometry, cells, base)
    grid, lg, lv = coarse_map(solver, box, n, comm)
    todo = [(test, br) for test in TESTS for br in brackets(grid, lg, lv, test)]
    curves = []
    while todo:  # a round: one bracket of each test function (one curve each, as a rule), each a job
        picked = [next(item for item in todo if item[0] == test) for test in TESTS if any(t == test for t, _ in todo)]
        traced = map_jobs(lambda item: trace_boundary(solver, *item, box), picked, comm)  # type: ignore[call-arg]
        curves += [(item[0], c) for item, c in zip(picked, traced) if c]
        todo = [(test, br) for test, br in todo if not any(br is b for _, b in picked)
                and not any(t == test and crosses(c["points"], br[0], br[1]) for t, c in curves)]
    every = [{**row, "curve": k} for k, (_, c) in enumerate(curves) for row in c["rows"]]
    rows = [row for row in every if row["confirmed"]]  # an unconfirmed point is not a boundary point
    keys = ("curve", "boundary", "test", "Gamma", "V0", "peak_A", "peak_r",
                                                          "growth", "growth_coarse", "kappa", "centre", "edge", "class_minus",
                                                          "class_plus", "confirmed", "cells", "normal_Gamma", "normal_V0", "shift")
    solves = comm.allreduce(solver.solves, op=MPI.SUM)
    summary = {"geometry": geometry.name, "alpha": base.alpha, "cells": cells, "box": box, "grid": n,
               "curves": [{"test": t, "ends": c["ends"], "points": len(c["rows"]),
                           "boundaries": sorted({r["boundary"] for r in c["rows"]}),
                           "confirmed": sum(r["confirmed"] for r in c["rows"])} for t, c in curves],
               "stability_survey": _survey(grid), "points": len(rows), "unconfirmed": {f"Gamma={r['Gamma']:.5g},V0={r['V0']:.5g}":
                                                    f"{r['class_minus']} | {r['class_plus']}"
                                                    for r in every if not r["confirmed"]},
               "solves": solves, "ranks": comm.size, "convergence": None}
    if finer:
        summary["convergence"] = convergence(geometry, finer, base, rows, comm)
    summary["wall_s"] = time.perf_counter() - wall0
    if comm.rank == 0:
        os.makedirs(out, exist_ok=True)
    columns = {key: [row.get(key, float("nan")) for row in rows] for key in keys}
    write_csv(os.path.join(out, "boundaries.csv"), columns, comm)
    write_json(os.path.join(out, "summary.json"), summary, comm)
    if comm.rank == 0:
        from ..io.plotting import plot_boundaries

        plot_boundaries(grid, lg, lv, curves, os.path.join(out, "boundaries.png"),
                        f"{geometry.name}, alpha = {base.alpha:g}, {cells} cells")
    moved = summary["convergence"]
    log(f"boundaries: {len(curves)} curve(s), {len(rows)} confirmed points ({len(every) - len(rows)} not), "
        f"{solves} steady solves, {summary['wall_s']:.1f} s; "
        + (f"the points move by at most {moved['max_shift']:.2g} (ln Gamma, ln V0) from {cells} to {finer} cells"
           if moved and moved["max_shift"] is not None else "convergence not checked (--convergence 0)"))
    return summary, rows


def _survey(grid):
    """The coarse map's growth rates: how many were computed and settled (:func:`_value`), the
    largest, the unstable nodes, and the unsettled ones (no evidence of a fold or a Hopf)."""
    states = [f for f in grid.values() if f is not None]
    settled = [f for f in states if _value(f, "growth") is not None]
    return {"nodes": len(grid), "steady": len(states), "growth_settled": len(settled),
            "max_growth": max((f["growth"] for f in settled), default=None),
            "unstable": [f"Gamma={f['Gamma']:.4g},V0={f['V0']:.4g}: {f['growth_coarse']:.3g} / {f['growth']:.3g}"
                         for f in settled if f["growth"] > 0],
            "unsettled": [f"Gamma={f['Gamma']:.4g},V0={f['V0']:.4g}: {f['growth_coarse']:.3g} / {f['growth']:.3g}"
                          for f in states if _value(f, "growth") is None]}


def convergence(geometry, cells, base, rows, comm) -> dict[str, Any]:
    """How far the boundary points move on ``cells`` cells: each point located again
    along its curve's normal (secant from the point; each point a job of the scheduler);
    the shift in ln Gamma, ln V0 (a relative distance), also each row's 'shift'."""
    solver = Solver(geometry, cells, base)

    def shift(row) -> float:
        x = np.log([row["Gamma"], row["V0"]])
        normal = np.array([row["normal_Gamma"], row["normal_V0"]])
        g = solver.g(row["test"])
        s, _ = secant_root(lambda s: g(x + s * normal), 0.0, 1e-4)
        return float("nan") if s is None else abs(s)
    moved = np.array(map_jobs(shift, rows, comm), dtype=float)
    for row, s in zip(rows, moved):
        row["shift"] = float(s)
    return {"cells": cells, "max_shift": float(np.nanmax(moved)) if len(moved) else None,
            "median_shift": float(np.nanmedian(moved)) if len(moved) else None,
            "not_located": int(np.sum(~np.isfinite(moved)))}

