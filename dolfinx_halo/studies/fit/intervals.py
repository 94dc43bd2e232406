"""Profile-likelihood intervals: what the data allow of each parameter when the
others are refitted.

The Gauss-Newton standard errors are the cost's curvature at the minimum; where
the cost's valley is long and curved (two parameters that nearly enter as one
combination, as Gamma and V0 do when alpha is small: the alpha = 0 profile
depends on Gamma / V0 alone) they can be far too small. The profile interval
of parameter j is the set of theta_j whose constrained minimum (the other
parameters and the scales refitted) costs at most

    cost_min + DELTA_CHI2 s^2 / 2,     s^2 = |r|^2 / (n - m),

DELTA_CHI2 = 1: one standard error where the cost is quadratic (the verdicts' intervals);
CHI2_95 = 3.84 (the 0.95 quantile of chi^2 with one degree of freedom): the 95 % interval. Each end is
walked to from the minimum in steps that double (each a local search from the
last), bracketed, and placed by interpolating sqrt(cost - cost_min), linear in
theta_j where the cost is quadratic. An end that reaches the search's bound
(dolfinx_halo.studies.fit.problem.FITTABLE), or lies beyond a factor
e^OPEN_BEYOND of the estimate, is open: the data bound the parameter on one side
only, or not at all.
"""

import math
from typing import Any

import numpy as np

from . import search

DELTA_CHI2 = 1.0
CHI2_95 = 3.841458820694124
MAX_STEPS = 14
#: an end further than this from the estimate (ln units: a factor e^3 = 20) is not walked to: open
OPEN_BEYOND = 3.0


def profile_interval(problem, theta, j, cost_min, s2, first_step,
                     delta=DELTA_CHI2) -> tuple[float | None, float | None, int]:
    """(low, high) of ln p_j, None for an end that is open (see the module docstring),
    and the local searches it took."""
    lo, hi = problem.bounds()
    target = cost_min + 0.5 * delta * s2
    ends, searches = [], 0
    for direction in (-1.0, 1.0):
        t_prev, c_prev, start = theta[j], cost_min, np.array(theta, float)
        h, end = first_step, None
        for _ in range(MAX_STEPS):
            t = float(np.clip(t_prev + direction * h, lo[j], hi[j]))
            found = search.local(problem, start, fixed=(j, t))
            searches += 1
            c = found["cost"]
            if c is None:  # no steady state there: closer steps
                h /= 2.0
                continue
            if c >= target:
                a, b = math.sqrt(max(c_prev - cost_min, 0.0)), math.sqrt(c - cost_min)
                u = math.sqrt(target - cost_min)
                end = t_prev + (u - a) / (b - a) * (t - t_prev) if b > a else t
                break
            t_prev, c_prev, start = t, c, found["theta"]
            if t in (lo[j], hi[j]) or abs(t - theta[j]) >= OPEN_BEYOND:
                break
            h *= 2.0
        ends.append(end)
    return ends[0], ends[1], searches


def intervals(problem, theta, cost_min, s2, relative_se, delta=DELTA_CHI2) -> dict[str, dict[str, Any]]:
    """{name: {'low', 'high' (values, None: open), 'searches'}} of every fitted parameter (at
    cost_min + delta s^2 / 2)."""
    out = {}
    for j, name in enumerate(problem.names):
        step = float(np.clip(relative_se[name], 0.02, 1.0)) if np.isfinite(relative_se[name]) else 0.5
        low, high, n = profile_interval(problem, theta, j, cost_min, s2, step * math.sqrt(delta), delta)
        out[name] = {"low": None if low is None else math.exp(low), "high": None if high is None else math.exp(high),
                     "searches": n}
    return out


def interval_width(estimate, interval) -> float:
    """The larger of ln(high / estimate) and ln(estimate / low); inf where an end is open."""
    if interval["low"] is None or interval["high"] is None:
        return math.inf
    return max(math.log(interval["high"] / estimate), math.log(estimate / interval["low"]))
