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

Certificate. A backward-Euler step of length dT measures the steady residual
F only as (I/dT + J)^(-1) F / dT, which is small at a large pseudo-time step
even far from a steady state. So when the rates fall below ``tol``, one more
step of the short dT_check = h / max(V0, |V|) (Courant number 1, and at most
0.1 / max(1, Gamma)) is taken: its rates measure F itself, and the state is
steady (certified) only if they are below ``tol`` too. Otherwise the
pseudo-time step is halved and the loop goes on. The step is also halved when
the rates stall (no 30 % decrease of their minimum over a window of 100
steps): a lagged V-e coupling can lock into a limit cycle at the singular
centre at a large dT that disappears at a smaller one.
"""

import time
from dataclasses import dataclass, field

from .solvers import SolverError


def step_size(model, cfl=1.0):
    """dT = cfl * h_min / max(V0, max|V|): a Courant number ``cfl`` for the
    fastest flow (the boundary speed V0 unless myosin speeds the flow up)."""
    speed = max(float(model.c.V0.value), model.max_speed())
    return cfl * model.h_min() / speed


def check_step(model):
    """dT_check of the steady-state certificate (see the module docstring)."""
    return min(step_size(model, 1.0), 0.1 / max(1.0, float(model.c.Gamma.value)))


#: steps per window of the stall test, and the decrease it asks for
STALL_WINDOW, STALL_FACTOR = 100, 0.7


@dataclass
class RunResult:
    steps: int = 0
    t_end: float = 0.0
    steady: bool = False
    residual: float = float("inf")
    rates: tuple = (float("inf"), float("inf"))
    wall_s: float = 0.0
    history: list = field(default_factory=list)  # (t, r_A, r_e) per step
    dt_final: float = 0.0  # the pseudo-time step at the end (halved by the steady loop)
    check_rates: tuple | None = None  # rates of the certificate step, when steady


def integrate(model, dt, T=None, steady=False, tol=1e-6, T_max=200.0, observers=(), t0=0.0,
              step0=0, max_steps=None):
    """Advance ``model`` with steps of ``dt`` up to time T, or, with ``steady``,
    until both mean rates fall below ``tol`` and a check step certifies it (or
    T_max is reached: then ``result.steady`` is False); see the module
    docstring. ``observers`` are called as obs(model, t, step) after each step,
    and with ``final=True`` once at the end; an observer's optional
    ``start(model, t0, step0)`` is called before the first step. A steady
    search also gives up after ``max_steps`` steps, if given."""
    if (T is None) == (not steady):
        raise ValueError("give exactly one of T or steady=True")
    t_stop = T_max if steady else T
    result = RunResult(t_end=t0, steps=step0)
    start = time.perf_counter()
    t, step = t0, step0
    for obs in observers:
        if hasattr(obs, "start"):
            obs.start(model, t, step)
    def take(h):
        nonlocal t, step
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
        return max(rates)

    window = []
    while t < t_stop - 1e-12 * max(1.0, t_stop):
        residual = take(min(dt, t_stop - t))
        if not steady:
            continue
        if max_steps is not None and step - step0 >= max_steps:
            break
        if residual < tol:
            dt_check = check_step(model)
            if dt > dt_check:
                if t >= t_stop:  # no time left for the check step
                    break
                take(dt_check)
            result.check_rates = tuple(result.rates)
            if max(result.check_rates) < tol:
                result.steady = True
                break
            dt, window = max(dt / 2, dt_check), []
            continue
        window.append(residual)
        if len(window) == 2 * STALL_WINDOW:
            if min(window[STALL_WINDOW:]) > STALL_FACTOR * min(window[:STALL_WINDOW]):
                dt = min(dt, max(dt / 2, check_step(model)))  # never below dT_check, never up
            window = window[STALL_WINDOW:]
    result.t_end, result.steps, result.dt_final = t, step, dt
    result.wall_s = time.perf_counter() - start
    for obs in observers:
        obs(model, t, step, final=True)
    return result
