"""Many steady states of one discretisation: parameter sweeps on one Model
whose fem.Constants change between points (nothing is recompiled).

Each point is solved by the driver: Newton (default) by continuation from the
converged states of earlier points (the caller orders the points so that
neighbours are near, e.g. :func:`dolfinx_halo.studies.phase.dealt_rows`; the
'continuation' strategy), or the certified pseudo-time loop from the uniform
state; a state that fails a resolution check is refined
(:func:`dolfinx_halo.driver.refinement.refine`). A point with no steady state
is reported with the reason, never coloured as a phase. Sweeps split their
points across the ranks of a communicator (each rank its own Model on
COMM_SELF), gather the results in the order of the points, and on more than
one rank retry in a second pass each point no rank found from the nearest
states any rank found.
"""

import time
from dataclasses import dataclass, replace

import numpy as np
from mpi4py import MPI

from ..centre import centre_report
from ..driver.refinement import refine as refine_state
from ..driver.probe import diagnose
from ..driver.probe import diagnosis_in_words
from ..driver.strategies import Continuation, Newton, PseudoTime
from ..driver.strategies.continuation import distance
from ..evaluation import radial_profile
from ..model import Model
from ..model.timestep import step_size
from ..solvers.stability import stability_facts

#: where the maximum of A lies
LOCATIONS = ("centre", "shell", "edge")
#: a refined point falls back on PTC from the uniform state only up to this many cells
#: (PTC at 6400 cells cost ~3 s a point in demo_phase)
PTC_MAX_CELLS = 500
#: the steady solvers a sweep continues from converged neighbours (the others start afresh)
CONTINUED = ("newton",)
#: how many more converged states (nearest in parameters) a failed point starts from
MORE_NEIGHBOURS = 2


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


def classify(r, A, margin=1e-3):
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


def solve_point(model, params, solver="newton", starts=(), cfl=16.0, tol=1e-6, newton_tol=1e-10,
                 T_max=200.0, max_steps=20_000, stability=True, pseudo_time_steps=0, refine="auto",
                 finer=None, probe=False):
    """Steady state of ``model`` at ``params``. For newton, ``starts`` are
    converged neighbours (Parameters, state arrays (A, e, V)) to continue
    from (the 'continuation' strategy: the first with its halvings, the others with one);
    without any, PTC from the uniform state; ``pseudo_time_steps`` is the
    budget of the last resort (the newton strategy's time loop), off by default: over
    the 900 points of demo_phase's alpha = 1 panel, 2000 such steps found no
    steady state that continuation and PTC had missed, and cost 28 s.
    With ``refine`` 'auto', a state that fails a resolution check is solved
    again from it on twice the cells (dolfinx_halo.driver.refinement), on Models
    kept in ``finer`` (cells -> Model), until its checks pass or the cap; the
    point is reported on the mesh it ended on, while ``model`` keeps the
    coarse state for the continuation of the next point. With ``probe``, a point still
    uncertified is probed (:func:`_probed`): certified from where its time loop settles,
    else reported with the diagnosis."""
    wall0 = time.perf_counter()
    model.update_parameters(params)
    if solver in CONTINUED:
        strategy = Continuation(target=params, starts=list(starts), tol=newton_tol, stability=stability,
                                pseudo_time_steps=pseudo_time_steps)
    else:
        model.set_initial_state()
        strategy = PseudoTime(dt=step_size(model, cfl), tol=tol, T_max=T_max, max_steps=max_steps)
    result = strategy.run(model)
    found = result.found
    solved = model
    if refine == "auto":
        result, solved, _ = refine_state(model, result, tol=newton_tol, stability=stability, finer=finer,
                                         ptc_max_cells=PTC_MAX_CELLS)
    diagnosis = {}
    if probe and not result.steady and model.geometry.probe_cells(model.cells) is not None:
        result, solved, diagnosis = _probed(model, result, solved, newton_tol, stability)
        found = found or (result.steady and solved is model)
    profile = _profile(solved)
    r, A = profile["r"], profile["A"]
    centre = centre_report(profile, solved.params, solved.geometry.dim)
    singular = centre["singular"]  # no node value at a singular centre is a peak or a centre value
    rates = result.check_rates if result.check_rates else result.rates
    i = int(np.argmax(np.where(r >= centre["resolved_to"], A, -np.inf))) if singular else int(np.argmax(A))
    stable, max_growth, oscillatory = stability_facts(result.stability)
    return PointResult(params=params.as_dict(), steady=result.steady, status=result.status, solver=solver,
                        t_end=result.t_end, steps=result.steps, residual=float(result.residual),
                        rate_A=float(rates[0]), rate_e=float(rates[1]), peak_r=float(r[i]), peak_A=float(A[i]),
                        centre_A=float("nan") if singular else float(A[0]), min_A=float(np.min(A)),
                        location=(classify(r, A) if result.steady else
                                  "unresolved" if result.status == "unresolved" else "not steady"),
                        stable=stable, max_growth=float("nan") if max_growth is None else max_growth,
                        oscillatory=oscillatory,
                        wall_s=time.perf_counter() - wall0, how=result.message,
                        error="" if result.steady else result.message, found=found, cells=solved.cells,
                        failed_checks=tuple(result.failed_checks), centre_exponent=centre["A_exponent"],
                        centre_exponent_predicted=_number(centre["A_exponent_predicted"]),
                        diagnosis=diagnosis.get("kind", ""),
                        why="" if not diagnosis else diagnosis_in_words(diagnosis)[:300], profile=profile)


def _probed(model, result, solved, tol, stability):
    """A point that continuation, PTC and refinement leave uncertified, probed
    (dolfinx_halo.driver.probe: the model's own dynamics from the uniform state, on
    the geometry's probe mesh): where its time loop settles, Newton certifies the
    state it reached, its checks passed (on the sweep's mesh, else the probe's).
    (result, Model, diagnosis)."""
    diagnosis = diagnose(model.geometry, model.params, model.cells, model.comm)
    probe = diagnosis.pop("model", None)
    if probe is None:
        return result, solved, diagnosis
    newton = Newton(tol=tol, initial="current", fallback=False, stability=stability, ptc_from_current=True)
    for held in (model, probe):
        if held is model:
            if not model.geometry.transfer(probe, model):
                continue
            model.solve_velocity()
        again = newton.run(held)
        if held is probe and not again.steady:  # the probe's mesh, refined where a check asks
            again, held, _ = refine_state(probe, again, tol=tol, stability=stability, ptc_max_cells=PTC_MAX_CELLS)
        if again.steady:
            again.message = (f"{result.message}; then {diagnosis_in_words(diagnosis)}, and Newton from it on "
                             f"the {'probe' if held is probe else 'sweep'}'s mesh")
            return again, held, diagnosis
    return result, solved, diagnosis


def _number(x):
    return float("nan") if x is None else float(x)


def _profile(model):
    """{r, A, e, V} on every rank."""
    columns = radial_profile({"A": model.A, "e": model.e, "V": model.velocity_in_Q()})
    return model.comm.bcast(columns, root=0)


def sweep(geometry, cells, points, comm=MPI.COMM_WORLD, log=None, solver="newton", chunks=None, **options):
    """Steady states at each Parameters of ``points`` (see the module
    docstring); returns the SteadyResults in the order of ``points`` on every
    rank. ``chunks``, if given, lists the indices each rank solves, in order
    (default: contiguous runs of equal length). ``log`` (if given) hears of
    the progress ten times a rank."""
    points = list(points)
    if chunks is None:
        bounds = np.linspace(0, len(points), comm.size + 1).round().astype(int)
        chunks = [list(range(bounds[r], bounds[r + 1])) for r in range(comm.size)]
    mine = list(chunks[comm.rank])
    results = {}
    states = {}  # point index -> state found on this rank's coarse Model (for the second pass)
    if mine:
        model = Model(geometry, points[mine[0]], cells, comm=MPI.COMM_SELF)
        wall0 = time.perf_counter()
        every = max(1, len(mine) // 10)
        converged = []  # (Parameters, state) of this rank's solved states on ``model``, newest last
        finer = {}  # refined Models, by cells
        for k, i in enumerate(mine):
            p = points[i]
            starts = []
            if solver in CONTINUED and converged:
                last = converged[-1] if results[mine[k - 1]].found else None
                others = sorted((c for c in converged if c is not last), key=lambda c: distance(c[0], p))
                starts = ([last] if last else []) + others[:MORE_NEIGHBOURS]
            results[i] = solve_point(model, p, solver=solver, starts=starts, finer=finer, **options)
            if results[i].found:
                converged.append((p, model.snapshot()))
                states[i] = converged[-1][1]
            if log is not None and ((k + 1) % every == 0 or k + 1 == len(mine)):
                log(f"sweep: rank {comm.rank} has done {k + 1} of its {len(mine)} points "
                    f"({time.perf_counter() - wall0:.1f} s)")
    gathered = {}
    for part in comm.allgather(results):
        gathered.update(part)
    if solver in CONTINUED and comm.size > 1:
        _second_pass(geometry, cells, points, gathered, states, comm, options)
    return [gathered[i] for i in range(len(points))]


def _second_pass(geometry, cells, points, results, states, comm, options):
    """Points no rank found a steady state for, again from the nearest states
    found by any rank (a rank's own continuation path sees only its share of
    the grid), dealt to the ranks in turn; ``results`` is updated in place."""
    found = {}
    for part in comm.allgather(states):
        found.update(part)
    missing = [i for i in range(len(points)) if not results[i].found and not results[i].steady]
    if not missing or not found:
        return
    mine = missing[comm.rank::comm.size]
    redone = {}
    if mine:
        model = Model(geometry, points[mine[0]], cells, comm=MPI.COMM_SELF)
        finer = {}
        for i in mine:
            near = sorted(found, key=lambda j: distance(points[j], points[i]))[:MORE_NEIGHBOURS + 1]
            r = solve_point(model, points[i], starts=[(points[j], found[j]) for j in near], finer=finer,
                             **{**options, "probe": False})  # probed in the first pass
            if r.steady or (r.found and not results[i].diagnosis):  # a probe's diagnosis outranks an unresolved state
                r.how = f"second pass: {r.how}"
                redone[i] = r
    for part in comm.allgather(redone):
        results.update(part)


def grid(base, **axes):
    """Parameters for every combination of the values in ``axes`` (name ->
    sequence), the first axis varying slowest, other values from ``base``."""
    names = list(axes)
    mesh = np.meshgrid(*[np.asarray(axes[n], dtype=float) for n in names], indexing="ij")
    return [replace(base, **{n: float(m.flat[k]) for n, m in zip(names, mesh)})
            for k in range(mesh[0].size)]
