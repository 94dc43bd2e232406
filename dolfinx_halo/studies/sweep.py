"""Many steady states of one discretisation: parameter sweeps on one Model
whose fem.Constants change between points (nothing is recompiled).

Each point is one run of the sweep's Case at its parameters, by the one road
(:func:`dolfinx_halo.simulation.run` on the sweep's Model): Newton (default)
by continuation from the converged states of earlier points (the caller orders
the points so that neighbours are near, and may give the paths: a phase diagram's
rows), or the certified pseudo-time
loop from the uniform state; refinement, the probe (the Case's ``diagnose``),
the checks, the peak and the profile are the run's. A point with no steady
state is reported with the reason, never coloured as a phase. A sweep's
continuation paths are the scheduler's jobs (each rank its own Model on
COMM_SELF, the next path to the rank that comes free), the results gathered in
the order of the points; a second pass retries each point no path found from
the nearest states any path found. The answers are the same on any number of ranks.
"""

import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from mpi4py import MPI

from ..driver.probe import diagnosis_in_words
from ..driver.result import stability_facts
from ..io import progress
from ..io.files import as_float
from ..parameters import Parameters
from ..schedule import map_jobs
from .solved import Solved
from ..simulation import run

#: where the maximum of A lies
LOCATIONS = ("centre", "shell", "edge")
#: the steady solvers a sweep continues from converged neighbours (the others start afresh)
CONTINUED = ("newton",)
#: how many more converged states (nearest in parameters) a failed point starts from
MORE_NEIGHBOURS = 2
#: a sweep's default continuation path: runs of CHAIN consecutive points
CHAIN = 8


@dataclass
class PointResult:
    params: dict
    steady: bool  # certified (newton: residual below tol; pseudo-time: see timestepping)
    status: str
    solver: str
    t_end: float
    steps: int
    residual: float
    rate_A: float  # pseudo-time: mean |dA/dT| of the check step
    rate_e: float
    peak_r: float
    peak_A: float
    centre_A: float
    min_A: float
    location: str  # one of LOCATIONS, "unresolved" (found, a check failed) or "not steady"
    stable: bool | None  # linear stability of the steady state (newton), None if not computed
    max_growth: float  # max Re sigma (< 0: stable)
    oscillatory: bool | None
    wall_s: float
    how: str = ""  # how it was found, or why not
    error: str = ""
    found: bool = False  # the solver converged (continuation may start from it), checks aside
    cells: int = 0  # the cells of the state reported (more than asked where refined)
    failed_checks: tuple = ()
    centre_exponent: float = float("nan")  # A ~ r^p at the centre, fitted (dolfinx_halo.centre)
    centre_exponent_predicted: float = float("nan")  # ... and predicted from the flow there
    diagnosis: str = ""  # the probe's kind for a point the steady search left uncertified (dolfinx_halo.driver.probe)
    why: str = ""  # ... in words
    profile: dict | None = None  # the radial profile of the state reported: r, A, e, V


def classify(r, A, margin=1e-3) -> str:
    """Location of the maximum of a radial profile A(r) on [0, 1] (sorted r):
    'edge' when no value exceeds the boundary value A(1) by a relative
    ``margin`` (a flat profile included), else 'centre' when none exceeds
    A(0) by it or the maximum is at the first node off the centre (a centre
    peak on the grid: the strain is singular there and a one-cell 'shell' is
    not resolved), else 'shell' (a density maximum on an interior shell)."""
    top = np.max(A)
    if top <= A[-1] * (1 + margin):
        return "edge"
    if int(np.argmax(A)) <= 1 or top <= A[0] * (1 + margin):
        return "centre"
    return "shell"


def solve_point(case, model, params, starts=(), finer=None) -> PointResult:
    """The steady state of ``case`` at ``params`` on ``model`` (the run of the
    one road): Newton continued from ``starts``, converged neighbours
    [(Parameters, state of ``model``)] nearest first (none: PTC from the uniform
    state); another solver from the uniform state. A state that fails a
    resolution check is refined on Models kept in ``finer`` (cells -> Model):
    the point is reported on the mesh it ended on, while ``model`` keeps the
    coarse state for the continuation of the next point. A PointResult."""
    wall0 = time.perf_counter()
    point = replace(case, params=params, from_start=False)  # a study point: not marched (driver/start.py)
    continued = (case.solver or "newton") in CONTINUED
    result = run(point, comm=MPI.COMM_SELF, log=lambda *a, **k: None, model=model,
                 starts=list(starts) if continued else None, finer=finer,
                 initial_state=None if continued else (lambda m: m.set_initial_state()))
    return point_result(result, params, case.solver or "newton", time.perf_counter() - wall0)


def point_result(result, params, solver, wall_s) -> PointResult:
    """The PointResult of one run of a sweep (its summary's peak, centre and stability)."""
    s, profile = result.summary, result.profile
    r, A = profile["r"], profile["A"]
    centre = s["centre"]
    stable, max_growth, oscillatory = stability_facts(s.get("stability"))
    rates = result.check_rates if result.check_rates else result.rates
    diagnosis = result.diagnosis or s.get("found_by_probe") or {}  # why no answer, or how the probe found it
    return PointResult(params=params.as_dict(), steady=result.steady, status=result.status, solver=solver,
                        t_end=result.t_end, steps=result.steps, residual=float(result.residual),
                        rate_A=float(rates[0]), rate_e=float(rates[1]), peak_r=float(s["peak_r"]),
                        peak_A=float(s["peak_A"]), centre_A=as_float(s["centre_A"]), min_A=float(np.min(A)),
                        location=(classify(r, A) if result.steady else
                                  "unresolved" if result.status == "unresolved" else "not steady"),
                        stable=stable, max_growth=as_float(max_growth), oscillatory=oscillatory,
                        wall_s=wall_s, how=result.message, error="" if result.steady else result.message,
                        found=result.found_first, cells=result.model.cells,
                        failed_checks=tuple(result.failed_checks), centre_exponent=as_float(centre["A_exponent"]),
                        centre_exponent_predicted=as_float(centre["A_exponent_predicted"]),
                        diagnosis=diagnosis.get("kind", ""),
                        why="" if not diagnosis else diagnosis_in_words(diagnosis)[:300], profile=profile)


def sweep(case, points, comm=MPI.COMM_WORLD, log=None, chains=None) -> list[PointResult]:
    """Steady states of ``case`` (its geometry, cells, solver, tolerances,
    refinement and probe) at each Parameters of ``points`` (see the module
    docstring); returns the PointResults in the order of ``points`` on every
    rank. ``chains`` lists the continuation paths (point indices, in order; default:
    runs of CHAIN consecutive points): each is one job of the scheduler
    (:func:`dolfinx_halo.schedule.map_jobs`), from a cold start at its first point, so
    an answer does not depend on how many ranks there are. ``log`` (if given) hears
    of each finished path; the runs themselves print nothing."""
    points = list(points)
    if chains is None:
        chains = [list(range(k, min(k + CHAIN, len(points)))) for k in range(0, len(points), CHAIN)]
    continued = (case.solver or "newton") in CONTINUED
    mine: dict = {}  # this rank's Model (built for its first point) and finer Models
    wall0, done = time.perf_counter(), [0]

    def walk(chain) -> tuple[dict[int, PointResult], dict[int, Any]]:
        model, finer = _models(mine, case, points[chain[0]])
        results: dict[int, PointResult] = {}
        states: dict[int, Any] = {}
        converged = Solved()  # this path's solved states on ``model``
        for k, i in enumerate(chain):
            p = points[i]
            starts = []
            if continued and len(converged):
                last = converged.newest() if results[chain[k - 1]].found else None
                starts = ([last] if last else []) + converged.nearest(p, MORE_NEIGHBOURS, besides=last)
            results[i] = solve_point(case, model, p, starts=starts, finer=finer)
            if results[i].found:
                converged.add(p, model.snapshot())
                states[i] = converged.newest()[1]
        done[0] += len(chain)
        if log is not None:
            log(f"sweep: rank {comm.rank} has done {done[0]} points ({time.perf_counter() - wall0:.1f} s)")
        return results, states

    with progress.silenced():
        gathered, found = {}, {}
        for results, states in map_jobs(walk, chains, comm, cost=len):
            gathered.update(results)
            found.update(states)
        if continued:
            _second_pass(case, points, gathered, found, comm, mine)
    return [gathered[i] for i in range(len(points))]


def _models(mine: dict, case, params):
    """(this rank's Model of the sweep, its finer Models): built once, for the first point it takes."""
    if "model" not in mine:
        mine.update(model=case.model(MPI.COMM_SELF, params=params), finer={})
    return mine["model"], mine["finer"]


def _second_pass(case, points, results, found, comm, mine):
    """Points no path found a steady state for, again from the nearest states found on
    any path (a path sees only its own points), each to the rank that comes free
    first; ``results`` is updated in place."""
    missing = [i for i in range(len(points)) if not results[i].found and not results[i].steady]
    if not missing or not found:
        return
    again = replace(case, diagnose=False)  # probed in the first pass
    every = Solved()  # every path's solved states, in the order found (nearest: ties to the first)
    for j in reversed(list(found)):
        every.add(points[j], found[j])

    def redo(i) -> PointResult | None:
        model, finer = _models(mine, case, points[i])
        r = solve_point(again, model, points[i], starts=every.nearest(points[i], MORE_NEIGHBOURS + 1), finer=finer)
        if r.steady or (r.found and not results[i].diagnosis):  # a probe's diagnosis outranks an unresolved state
            r.how = f"second pass: {r.how}"
            return r
        return None

    for i, r in zip(missing, map_jobs(redo, missing, comm)):
        if r is not None:
            results[i] = r


def grid(base, **axes) -> list[Parameters]:
    """Parameters for every combination of the values in ``axes`` (name ->
    sequence), the first axis varying slowest, other values from ``base``."""
    names = list(axes)
    mesh = np.meshgrid(*[np.asarray(axes[n], dtype=float) for n in names], indexing="ij")
    return [replace(base, **{n: float(m.flat[k]) for n, m in zip(names, mesh)})
            for k in range(mesh[0].size)]
