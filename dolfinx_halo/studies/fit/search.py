"""The minimum of a fit's cost 1/2 |r(theta)|^2 from several starts.

Starts: the coarse grid of GRID_FACTORS times the initial value of each fitted
parameter (clipped to its bounds; the scales at their least-squares values),
every point's cost computed (its steady state continued from the grid's earlier
points); the STARTS cheapest points are the starts of a local search. Each
local search is scipy's trust-region reflective least squares ('trf', which
keeps to the bounds; Levenberg-Marquardt proper, 'lm', does not) with the exact
Jacobian of :class:`.problem.Problem`. A trial point without a steady state
costs FAILED_COST times the start's cost, so the step is refused and the trust
region shrinks. The answer is the lowest minimum; every start and where it went
is kept.
"""

import itertools
import math
from typing import Any

import numpy as np
from mpi4py import MPI
from scipy.optimize import least_squares

from ...schedule import map_jobs
from ...solvers import SolverError

GRID_FACTORS = (1 / 3, 1.0, 3.0)
STARTS = 3
FAILED_COST = 1e3
#: two local searches found the same minimum when their costs agree to this (relative)
SAME = 1e-6
TOLERANCES = {"ftol": 1e-12, "xtol": 1e-10, "gtol": 1e-12}


def cost(problem, theta) -> float | None:
    """1/2 |r|^2 at theta, None where there is no steady state."""
    try:
        r = problem.residuals(theta)
    except SolverError:
        return None
    return 0.5 * float(r @ r)


def grid_starts(problem, theta0, starts=STARTS,
                factors=GRID_FACTORS) -> tuple[list[np.ndarray], list[tuple[np.ndarray, float | None]]]:
    """The ``starts`` cheapest points of the coarse grid around theta0 (each with
    its best scales), and the grid [(theta, cost or None)]."""
    lo, hi = problem.bounds()
    n = len(problem.names)
    grid: list[tuple[np.ndarray, Any]] = []  # (theta, cost or None)
    for combo in itertools.product(factors, repeat=n):
        theta = np.array(theta0, float)
        theta[:n] = np.clip(theta[:n] + np.log(combo), lo[:n], hi[:n])
        try:
            theta = problem.best_scales(theta)
        except SolverError:
            grid.append((theta, None))
            continue
        grid.append((theta, cost(problem, theta)))
    ranked = sorted((g for g in grid if g[1] is not None), key=lambda g: g[1])
    if not ranked:
        raise SolverError("no steady state at any point of the coarse grid of starts")
    return [theta for theta, _ in ranked[:starts]], grid


def local(problem, theta0, max_nfev=60, fixed=None) -> dict[str, Any]:
    """The local least-squares search from theta0: {'theta', 'cost', 'nfev', 'njev',
    'message', 'success'}; ``fixed`` = (j, value) holds theta_j at value (a profile
    likelihood's constrained minimum)."""
    lo, hi = problem.bounds()
    theta0 = np.clip(np.array(theta0, float), lo + 1e-12, hi - 1e-12)
    free = np.ones(len(theta0), bool)
    if fixed is not None:
        theta0[fixed[0]] = fixed[1]
        free[fixed[0]] = False
    c0 = cost(problem, theta0)
    if c0 is None:
        return {"theta": theta0, "cost": None, "nfev": 1, "njev": 0, "success": False,
                "message": "no steady state at the start"}
    penalty = math.sqrt(2 * FAILED_COST * max(c0, 1e-30))
    n = sum(len(p.R) for p in problem.profiles)

    def full(x) -> np.ndarray:
        theta = theta0.copy()
        theta[free] = x
        return theta

    def fun(x) -> np.ndarray:
        try:
            return problem.residuals(full(x))
        except SolverError:
            r = np.zeros(n)
            r[0] = penalty
            return r

    def jac(x) -> np.ndarray:
        try:
            return problem.jacobian(full(x))[:, free]
        except SolverError:
            return np.zeros((n, int(free.sum())))

    out = least_squares(fun, theta0[free], jac=jac, bounds=(lo[free], hi[free]), method="trf", x_scale="jac",
                        max_nfev=max_nfev, **TOLERANCES)
    theta = full(out.x)
    final = cost(problem, theta)
    return {"theta": theta, "cost": final, "nfev": int(out.nfev), "njev": int(out.njev or 0),
            "message": str(out.message), "success": bool(out.status > 0) and final is not None}


def search(problem, theta0, starts=STARTS, factors=GRID_FACTORS,
           comm=MPI.COMM_SELF) -> tuple[dict[str, Any], list[dict[str, Any]], list[tuple[np.ndarray, float | None]]]:
    """(best local search, [every local search with its start], grid) from the grid's starts,
    each local search a job of the scheduler over ``comm`` (every rank holds the problem)."""
    points, grid = grid_starts(problem, theta0, starts, factors)
    seeds = problem.found_states()  # the grid's states, alike on every rank

    def from_start(theta) -> dict[str, Any]:
        problem.restore_found(seeds)
        return {**local(problem, theta), "start": theta}
    runs = map_jobs(from_start, points, comm)
    good = [r for r in runs if r["cost"] is not None]
    if not good:
        raise SolverError("no local search from the starts found a steady state")
    best = min(good, key=lambda r: r["cost"])
    for r in runs:
        r["same_minimum"] = r["cost"] is not None and abs(r["cost"] - best["cost"]) <= SAME * max(best["cost"], 1e-300)
    return best, runs, grid
