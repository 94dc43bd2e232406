"""Many steady states of one discretisation: parameter sweeps on one Model
whose fem.Constants change between points (nothing is recompiled).

Each point is run from the uniform initial state to a *certified* steady
state (:func:`dolfinx_halo.timestepping.integrate`: mean rates below ``tol``,
confirmed by a short check step). Points that are not certified by T_max (in
units of 1 / min(1, Gamma)) or max_steps are reported as 'not steady' and
never coloured as a phase.

Sweeps split their points across the ranks of a communicator: each rank
builds its own Model on COMM_SELF and the results are gathered.
"""

import time
from dataclasses import dataclass, replace

import numpy as np
from mpi4py import MPI

from .evaluation import radial_profile
from .model import Model
from .solvers import SolverError
from .timestepping import RunResult, integrate, step_size

#: where the maximum of A lies
LOCATIONS = ("centre", "shell", "edge")


@dataclass
class SteadyResult:
    params: dict
    steady: bool  # certified (see the module docstring)
    t_end: float
    steps: int
    rate_A: float  # mean |dA/dT| of the check step
    rate_e: float
    peak_r: float
    peak_A: float
    centre_A: float
    location: str  # one of LOCATIONS, or "not steady"
    wall_s: float
    error: str = ""


def classify(r, A, margin=1e-3):
    """Location of the maximum of a radial profile A(r) on [0, 1] (sorted r):
    'edge' when no value exceeds the boundary value A(1) by a relative
    ``margin`` (a flat profile included), else 'centre' when none exceeds
    A(0) by it, else 'shell' (a density maximum on an interior shell)."""
    top = np.max(A)
    if top <= A[-1] * (1 + margin):
        return "edge"
    if int(np.argmax(A)) == 0 or top <= A[0] * (1 + margin):
        return "centre"
    return "shell"


def steady_state(model, params, cfl=16.0, tol=1e-6, T_max=200.0, max_steps=20_000, retries=2):
    """Certified steady state of ``model`` at ``params`` from the uniform
    initial state; after a solver failure (non-finite values) it starts again
    at a 4 times smaller Courant number, up to ``retries`` times. ``T_max`` is
    counted in units of the slowest decay time 1 / min(1, Gamma): a network
    that disassembles slowly needs a longer pseudo-time to settle."""
    wall0 = time.perf_counter()
    T_max = T_max / min(1.0, params.Gamma)
    model.update_parameters(params)
    failed = RunResult(t_end=np.nan, rates=(np.nan, np.nan))
    run, error = failed, ""
    for _ in range(retries + 1):
        model.set_initial_state()
        try:
            run = integrate(model, step_size(model, cfl), steady=True, tol=tol, T_max=T_max,
                            max_steps=max_steps)
            error = ""  # an earlier attempt's failure is forgotten
            break
        except SolverError as err:
            run, error = failed, str(err)
            cfl /= 4
    r, A = _profile(model)
    rates = run.check_rates if run.steady else run.rates
    i = int(np.argmax(A))
    return SteadyResult(params=params.as_dict(), steady=run.steady, t_end=run.t_end, steps=run.steps,
                        rate_A=float(rates[0]), rate_e=float(rates[1]), peak_r=float(r[i]),
                        peak_A=float(A[i]), centre_A=float(A[0]),
                        location=classify(r, A) if run.steady else "not steady",
                        wall_s=time.perf_counter() - wall0, error=error)


def _profile(model):
    comm = model.comm
    columns = radial_profile({"A": model.A})
    columns = comm.bcast(columns, root=0)
    return columns["r"], columns["A"]


def sweep(geometry, cells, points, comm=MPI.COMM_WORLD, log=None, **steady_options):
    """Certified steady states at each Parameters of ``points``, the points
    dealt round-robin to the ranks of ``comm`` (one COMM_SELF Model each);
    returns the SteadyResults in the order of ``points`` on every rank.
    ``log`` (if given) hears of the progress ten times."""
    points = list(points)
    mine = list(range(comm.rank, len(points), comm.size))
    results = {}
    if mine:
        model = Model(geometry, points[mine[0]], cells, comm=MPI.COMM_SELF)
        wall0 = time.perf_counter()
        every = max(1, len(mine) // 10)
        for k, i in enumerate(mine):
            results[i] = steady_state(model, points[i], **steady_options)
            if log is not None and ((k + 1) % every == 0 or k + 1 == len(mine)):
                log(f"sweep: rank {comm.rank} has done {k + 1} of its {len(mine)} points "
                    f"({time.perf_counter() - wall0:.0f} s)")
    gathered = {}
    for part in comm.allgather(results):
        gathered.update(part)
    return [gathered[i] for i in range(len(points))]


def grid(base, **axes):
    """Parameters for every combination of the values in ``axes`` (name ->
    sequence), the first axis varying slowest, other values from ``base``."""
    names = list(axes)
    mesh = np.meshgrid(*[np.asarray(axes[n], dtype=float) for n in names], indexing="ij")
    return [replace(base, **{n: float(m.flat[k]) for n, m in zip(names, mesh)})
            for k in range(mesh[0].size)]
