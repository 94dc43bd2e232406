"""Time integration: the step-size rule, the loop, and the steady-state test.

The loop knows nothing about files: observers (see :mod:`dolfinx_halo.output`)
are called after every step and decide from their own schedules what to do.

Steady state. The run is steady when the mean absolute rates

    r_A = |dA/dT|_L1 / |Omega|,   r_e = |de/dT|_L1 / |Omega|

both fall below ``tol``. The volume L1 norm is the natural one here: A and e
are conserved quantities, and in the halo regime the strain is singular at the
centre (e ~ R^-k with k < d, integrable) and e(0, T) keeps growing for a long
time, so a max norm on de/dT never settles, while the L1 rate of the singular
part decays like the volume h^d of the cells it lives in. Testing A alone can
call a state steady long before e settles, so both are tested.
"""

import time
from dataclasses import dataclass, field

from .solvers import SolverError


def step_size(model, cfl=1.0):
    """dT = cfl * h_min / max(V0, max|V|): a Courant number ``cfl`` for the
    fastest flow (the boundary speed V0 unless myosin speeds the flow up)."""
    speed = max(float(model.c.V0.value), model.max_speed())
    return cfl * model.h_min() / speed


@dataclass
class RunResult:
    steps: int = 0
    t_end: float = 0.0
    steady: bool = False
    residual: float = float("inf")
    rates: tuple = (float("inf"), float("inf"))
    wall_s: float = 0.0
    history: list = field(default_factory=list)  # (t, r_A, r_e) per step


def integrate(model, dt, T=None, steady=False, tol=1e-6, T_max=200.0, observers=(), t0=0.0,
              step0=0):
    """Advance ``model`` with steps of ``dt`` up to time T, or, with ``steady``,
    until both mean rates fall below ``tol`` (or T_max is reached: then
    ``result.steady`` is False). ``observers`` are called as obs(model, t, step)
    after each step, and with ``final=True`` once at the end; an observer's
    optional ``start(model, t0, step0)`` is called before the first step."""
    if (T is None) == (not steady):
        raise ValueError("give exactly one of T or steady=True")
    t_stop = T_max if steady else T
    result = RunResult(t_end=t0, steps=step0)
    start = time.perf_counter()
    t, step = t0, step0
    for obs in observers:
        if hasattr(obs, "start"):
            obs.start(model, t, step)
    while t < t_stop - 1e-12 * max(1.0, t_stop):
        h = min(dt, t_stop - t)
        try:
            rates = model.advance(h)
        except SolverError as err:
            raise SolverError(f"step {step + 1} at T = {t:.6g}: {err}") from err
        t += h
        step += 1
        result.history.append((t, *rates))
        result.rates, result.residual = rates, max(rates)
        for obs in observers:
            obs(model, t, step)
        if steady and result.residual < tol:
            result.steady = True
            break
    result.t_end, result.steps = t, step
    result.wall_s = time.perf_counter() - start
    for obs in observers:
        obs(model, t, step, final=True)
    return result
