"""The fit as a study: the search from several starts, its statistics, intervals and verdict
(FitResult), the request's checks and the parametric bootstrap (see the package's docstring)."""

import math
import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from mpi4py import MPI

from ...parameters import Parameters
from ...schedule import map_jobs
from ...solvers import SolverError
from . import search
from .problem import FITTABLE, Problem
from .profiles import Profile, read_profile, write_profile
from .intervals import CHI2_95, interval_width, intervals
from .noise import ITERATIONS, NOISE_MODELS, TOL, model_weights
from .statistics import gauss_newton, in_words
from .synthetic import droplets, synthetic_profile

#: a velocity's or a recovery's weight relative to the density's is settled when its factor moves by
#: less than this (ln units)
TOL_FACTOR = 1e-3

__all__ = ["FITTABLE", "FitResult", "Profile", "bootstrap", "droplets", "fit", "read_profile", "synthetic_profile",
           "write_profile"]

#: cells of the fit's graded radial mesh (noise-free estimates of a profile made on 800 cells: within 1.8e-5 at 200)
CELLS = 200


@dataclass
class FitResult:
    """estimates {name: value} (the fitted parameters, V0 the first droplet's),
    standard_errors {name: value}, scales (one per droplet), params (the
    Parameters of each droplet), stats (statistics.gauss_newton), words (the
    verdict), runs (every local search), grid (the coarse grid's costs),
    intervals {name: {'low', 'high'}} (profile likelihood, None: open; intervals_95
    the same at 95 %), spreads {name: the ln-spread its verdict comes from}, bootstrap
    (if one was made), problem (for refits), the noise model and its reweightings."""

    estimates: dict
    standard_errors: dict
    scales: list
    params: list
    stats: dict
    words: str
    runs: list
    grid: list
    problem: Problem
    theta: np.ndarray
    wall_s: float
    intervals: dict | None = None
    spreads: dict | None = None
    bootstrap: dict | None = None
    summary: dict | None = None  # fit.json's dict, once written (report.write)
    intervals_95: dict | None = None
    noise: str = "additive"
    reweightings: int = 0


def check_request(profiles, names, base=None) -> None:
    """Raise ValueError (one line) for a fit that cannot be made: an unknown or
    repeated parameter name, no profile, fewer points than unknowns, some
    droplets with a radius and some without, an initial value (``base``)
    outside the fit's range."""
    if not profiles:
        raise ValueError("give at least one profile")
    unknown = [n for n in names if n not in FITTABLE]
    if unknown:
        raise ValueError(f"cannot fit {', '.join(unknown)}: the parameters that can be fitted are "
                         f"{', '.join(FITTABLE)}")
    if not names or len(set(names)) != len(names):
        raise ValueError("name each fitted parameter once (e.g. --fit Gamma,V0,alpha)")
    unknowns = len(names) + len(profiles)  # the parameters and one scale per droplet
    points = sum(int(np.count_nonzero(p.weight > 0)) for p in profiles)
    if points <= unknowns:
        raise ValueError(f"{points} weighted points cannot fit {unknowns} unknowns ({len(names)} parameters and "
                         f"{len(profiles)} scale{'s' if len(profiles) > 1 else ''}): give more points")
    without = [p.radius_um is None for p in profiles]
    if any(without) and not all(without):
        raise ValueError("give the radius of every droplet or of none")
    for n in names if base is not None else ():
        lo, hi = FITTABLE[n]
        if not lo <= getattr(base, n) <= hi:
            raise ValueError(f"the initial {n} = {getattr(base, n):g} is outside the fit's range [{lo:g}, {hi:g}] "
                             f"(give one inside: --start {n}=VALUE)")


def fit(profiles, geometry="sphere", names=("Gamma", "V0", "alpha"), base=None, cells=CELLS, starts=search.STARTS,
        factors=search.GRID_FACTORS, profile_intervals=True, log=None, comm=MPI.COMM_SELF,
        noise="additive", velocities=None, recoveries=None) -> FitResult:
    """Least squares of ``profiles`` over the parameters ``names`` of the steady
    states of ``geometry`` (the others and the initial values from ``base``,
    Parameters; default the model's defaults); returns a :class:`FitResult`,
    whose verdicts come from each parameter's profile-likelihood interval
    (:mod:`.intervals`; with ``profile_intervals=False`` from the standard
    errors alone). The local searches from the starts are the scheduler's jobs over ``comm``
    (default COMM_SELF: this process alone; every rank of ``comm`` holds the problem and gets
    the whole result). ``noise``: the noise model (:mod:`.noise`; other than 'additive' the
    fit is reweighted from the model's means). ``velocities``: per droplet a measured velocity
    profile (:func:`.profiles.read_velocity`) or None, fitted jointly, its weight relative to the
    density's settled from the two residuals' variances; ``recoveries`` alike, per droplet a FRAP
    recovery (:func:`.recovery.read_recovery`) or None. SolverError if no start leads to a
    steady state."""
    wall0 = time.perf_counter()
    names = list(names)
    base = base or Parameters()
    check_request(profiles, names, base)
    if noise not in NOISE_MODELS:
        raise ValueError(f"the noise model is one of {', '.join(NOISE_MODELS)}, not {noise!r}")
    problem = Problem(profiles, geometry, names, base, cells, velocities=velocities, recoveries=recoveries)
    theta0 = np.array([math.log(getattr(base, n)) for n in names] + [0.0] * len(profiles))
    best, runs, grid = search.search(problem, theta0, starts, factors, comm)
    theta, reweightings = _reweighted(problem, best["theta"], noise)
    result = _result(problem, theta, runs, grid, wall0, profile_intervals)
    result.noise, result.reweightings = noise, reweightings
    if log:
        log(result.words)
    return result


def _reweighted(problem, theta, noise) -> tuple[np.ndarray, int]:
    """(theta, refits): the fit reweighted by the noise model at its own estimate until theta
    moves by less than TOL (:mod:`.noise`; SolverError if it does not within ITERATIONS refits);
    the data's weights are the base (1, or pixel counts)."""
    flows = any(v is not None for v in problem.velocities) or any(c is not None for c in problem.recoveries)
    if noise == "additive" and not flows:
        return theta, 0
    base = [p.weight for p in problem.profiles]
    for k in range(1, ITERATIONS + 1):
        s = problem.scales(theta)
        if noise != "additive":
            problem.reweight([model_weights(noise, w, s[j] * A, p.offset) for j, (w, p, (A, _, _))
                              in enumerate(zip(base, problem.profiles, problem.state(theta)))])
        factors = _factors(problem, theta)
        problem.reweight_velocities(factors.get("velocity", 1.0))
        problem.reweight_recoveries(factors.get("recovery", 1.0))
        factor = max(factors.values(), key=lambda f: abs(math.log(f)), default=1.0)
        found = search.local(problem, theta)
        if not found["success"]:
            raise SolverError(f"the fit reweighted for {noise} noise found no minimum: {found['message']}")
        moved, theta = float(np.max(np.abs(found["theta"] - theta))), found["theta"]
        if moved < TOL and abs(math.log(factor)) < TOL_FACTOR:
            return theta, k
    raise SolverError(f"the fit reweighted for {noise} noise did not settle in {ITERATIONS} refits "
                      f"(its last move {moved:.2g} in ln units)")


def _factors(problem, theta) -> dict[str, float]:
    """{kind: the density residuals' mean square over that kind's} for the velocity and recovery
    data present (each weighted as it stands): the factor on its weights that makes one sigma^2
    describe all."""
    parts = problem.parts(theta)
    density = float(np.mean(parts.pop("density") ** 2))
    return {kind: density / max(float(np.mean(r ** 2)), 1e-300) for kind, r in parts.items() if len(r)}


def _result(problem, theta, runs, grid, wall0, profile_intervals=True):
    J, r = problem.jacobian(theta), problem.residuals(theta)
    labels = problem.names + [f"scale_{k}" for k in range(len(problem.profiles))]
    stats = gauss_newton(J, r, labels, len(problem.names))
    estimates = {n: float(math.exp(t)) for n, t in zip(problem.names, theta)}
    rse = stats["relative_standard_errors"]
    se = {n: rse[n] * estimates[n] for n in problem.names}
    found, widths = None, {n: rse[n] for n in problem.names}
    wide = None
    if profile_intervals and stats["dof"] > 0:
        found = intervals(problem, theta, 0.5 * float(r @ r), stats["sigma"] ** 2, rse)
        wide = intervals(problem, theta, 0.5 * float(r @ r), stats["sigma"] ** 2, rse, delta=CHI2_95)
        widths = {n: max(rse[n], interval_width(estimates[n], found[n])) for n in problem.names}
        problem.state(theta)  # the models back at the estimate
    return FitResult(estimates=estimates, standard_errors=se, scales=problem.scales(theta).tolist(),
                     params=[problem.params(theta, k) for k in range(len(problem.profiles))], stats=stats,
                     words=in_words(estimates, stats, problem.names, found, widths), runs=runs, grid=grid,
                     problem=problem, theta=np.array(theta), wall_s=time.perf_counter() - wall0,
                     intervals=found, spreads=widths, intervals_95=wide)


def bootstrap(result, refits=100, seed=1, comm=MPI.COMM_SELF) -> dict[str, Any]:
    """The parametric bootstrap of ``result``: ``refits`` data sets made from the
    fitted profiles plus Gaussian noise of the fit's sigma (sigma / sqrt(w) a
    point; replicate k drawn from the generator seeded (seed, k)), each refitted by
    one local search from the estimate, each a job of the scheduler over ``comm``.
    Returns {'refits', 'failed', 'relative_std' {name: std of ln p}, 'relative_spread'
    {name: 1.4826 x the median absolute deviation of ln p, the std's robust estimate}, 'ratio'
    {name: Gauss-Newton relative standard error / relative_spread}}: a few refits that wander
    along a combination the data hardly determine inflate the std (Gamma and V0 of one profile:
    4 of 100 at 4.5-6.8 robust deviations made the std 1.45x the spread); the result's
    problem is left with its data."""
    problem = result.problem
    data = problem.profiles
    problem.restore_found([[] for _ in data])  # the estimate's state solved afresh: every refit's one seed
    fitted = [s * A for s, (A, _, _) in zip(result.scales, problem.state(result.theta))]
    sigma = result.stats["sigma"]
    seeds = problem.found_states()

    def refit(k) -> np.ndarray | None:
        problem.restore_found(seeds)
        rng = np.random.default_rng([seed, k])
        problem.profiles = [replace(p, intensity=f + sigma / np.sqrt(np.maximum(p.weight, 1e-300))
                                    * rng.standard_normal(len(f)) * (p.weight > 0))
                            for p, f in zip(data, fitted)]
        try:
            found = search.local(problem, result.theta)
        except SolverError:
            found = {"success": False}
        finally:
            problem.profiles = data
        return found["theta"][:len(problem.names)] if found["success"] else None
    every = map_jobs(refit, range(refits), comm)
    thetas: list | np.ndarray
    thetas, failed = [t for t in every if t is not None], sum(t is None for t in every)
    thetas = np.array(thetas)
    std = {n: float(np.std(thetas[:, j], ddof=1)) for j, n in enumerate(problem.names)} if len(thetas) > 1 else {}
    spread = {n: float(1.4826 * np.median(np.abs(thetas[:, j] - np.median(thetas[:, j]))))
              for j, n in enumerate(problem.names)} if len(thetas) > 1 else {}
    ratio = {n: result.stats["relative_standard_errors"][n] / spread[n] if spread.get(n) else None for n in spread}
    return {"refits": len(thetas), "failed": failed, "relative_std": std, "relative_spread": spread, "ratio": ratio}

