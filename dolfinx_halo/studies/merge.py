"""The merge of two halos (the paper's Fig. 6; the scene demo_merge): the steady
halo of a square of edge 1/2, two copies of it side by side in the unit square
evolved until they merge, the merge time located within a step, its error bar
from the same merge at twice the step, and the merged steady state by Newton.
"""

import hashlib
import json
import os
import shutil
from dataclasses import replace

import numpy as np
from mpi4py import MPI
from scipy.signal import find_peaks

from ..case import Case
from ..evaluation import PointEvaluator
from ..io.checkpoint import latest_checkpoint, lookup, read_fields
from ..io.files import write_json
from ..io.frames import FrameWriter
from ..parameters import Parameters
from ..simulation import run

MERGE_CASE = Case(
    geometry="square",
    params=Parameters(alpha=0.1, Gamma=2.5, V0=1.0, M=0.0, B=0.0, nu=1.0),
    cells=64,  # per unit length: 32 across each small square; a multiple of 4
    T=20.0,  # time-accurate up to the merge (+ MERGED_FOR), at most to T
    rtol=1e-3,  # adaptive BDF2 of the coupled system, with steps of at most dt:
    dt=0.04,  # the merge time to ~0.03 %, with a bar of ~0.07 % (see COMPANION_ERROR_RATIO)
    output_interval=0.25,
)
QUICK_MERGE = {"cells": 16}
FRAMES = (0.0, 0.5, 1.0, 2.0, 4.0, 8.0)
#: how long the time loop goes on after the merge
MERGED_FOR = 0.5
#: the merge time's error bar: the same merge at twice the largest step (dt), or, without one,
#: at 8 x rtol; the error at dt is taken as |t - t_companion| / COMPANION_ERROR_RATIO. The merge
#: time converges at first order in the largest step, not at BDF2's second (the rtol-controlled
#: phases and the event location stay): 64 cells, rtol 1e-3: 3.43792, 3.43566, 3.43447, 3.43475
#: at steps of at most 0.08, 0.04, 0.02, 0.01 (the last two with solves 10 x tighter), order
#: 0.93; 16 cells: 1.91498, 1.91418, 1.91374 at 0.16, 0.08, 0.04, order 0.85. So the ratio is
#: 2^1 - 1 = 1: the bar is the whole difference (0.0023 at 64 cells, against an error of ~0.001).
#: Steps set by rtol alone wander more (3.4540, 3.4495, 3.4448 at 1e-3 as the solver changed).
COMPANION_ERROR_RATIO = 1.0

FRAMES = (0.0, 0.5, 1.0, 2.0, 4.0, 8.0)


def ridge_prominences(values, rel_prominence=0.02):
    """Prominences of the interior local maxima of a sampled line whose
    prominence is above ``rel_prominence`` times the range of the values,
    relative to that range (scipy.signal.find_peaks)."""
    v = np.asarray(values)
    span = v.max() - v.min()
    if not span > 0:
        return []
    _, props = find_peaks(v, prominence=rel_prominence * span)
    return list(props["prominences"] / span)


def count_ridges(values, rel_prominence=0.02):
    """Number of ridges of a sampled line (see :func:`ridge_prominences`)."""
    return len(ridge_prominences(values, rel_prominence))


class MergeMonitor:
    """Observer: after every step, A sampled along y = 1/2 and its ridge
    crossings counted; the merge time is located between the two steps where
    the count first drops to two or fewer, on the quadratic in time through
    the last three samples (the integrator's own accuracy: BDF2 is
    second order), by bisection to MERGE_TIME_TOL. ``stop`` is set once the
    halos have been merged for ``stop_after`` (if given)."""

    def __init__(self, samples=401, stop_after=None):
        x = np.linspace(0.0, 1.0, samples)[1:-1]
        self.points = np.column_stack([x, np.full_like(x, 0.5), np.zeros_like(x)])
        self.history = []  # (t, ridges) after every step
        self.recent = []  # the last three (t, samples of A)
        self.merge_time = self.merged_step = None
        self.evaluator = None  # made at the start, once the mesh exists
        self.stop_after, self.stop = stop_after, False

    def measure(self, model, t):
        A = self.evaluator({"A": model.A})["A"][:, 0]
        prominences = ridge_prominences(A)
        ridges = len(prominences)
        self.history.append((t, ridges))
        self.recent = [*self.recent[-2:], (t, A)]
        if self.merge_time is None and ridges <= 2 and self.history[0][1] > 2 and len(self.recent) > 1:
            self.merged_step = t
            self.merge_time = locate_merge(self.recent)
        self._limit_step(t, min(prominences, default=0.0) - 0.02 if ridges > 2 else None)
        if self.stop_after is not None and self.merge_time is not None:
            self.stop = t >= self.merge_time + self.stop_after - 1e-9

    def _limit_step(self, t, margin):
        """max_step (heeded by the bdf2 strategy): as the weakest ridge's margin
        above the counting threshold falls, a step of MERGE_STEP_FRACTION of
        the time it would take to vanish at its current rate, at least
        MERGE_MIN_STEP; no limit once merged or while the margin grows."""
        previous, self._margin = self._margin, (t, margin)
        self.max_step = None
        if margin is None or previous is None or previous[1] is None or not margin < previous[1]:
            return
        remaining = margin * (t - previous[0]) / (previous[1] - margin)
        self.max_step = max(MERGE_STEP_FRACTION * remaining, MERGE_MIN_STEP)

    def start(self, model, state):
        self.evaluator = PointEvaluator(model.mesh, self.points)
        self._margin, self.max_step = None, None
        self.measure(model, state.t)

    def __call__(self, model, state):
        self.measure(model, state.t)


#: the merge time is located to this (far below any time-step error)
MERGE_TIME_TOL = 1e-8
#: steps as the ridges fade: this fraction of the time left until they vanish, at least the
#: smallest step (the merge time is then located on the interpolant of a short step: with
#: steps of 0.2 across the merge it moved by 0.5 % with the step sequence, at rtol 1e-3)
MERGE_STEP_FRACTION, MERGE_MIN_STEP = 0.5, 0.01


def locate_merge(recent):
    """The time in the last step at which the interpolant of the sampled A
    through ``recent`` (two or three (t, samples), newest last; linear with
    two) first has at most two ridges: bisection, the step's start having
    more than two."""
    ts = [t for t, _ in recent]

    def sampled(t):
        weights = [np.prod([(t - ts[m]) / (ts[j] - ts[m]) for m in range(len(ts)) if m != j])
                   for j in range(len(ts))]
        return sum(wj * a for wj, (_, a) in zip(weights, recent))

    lo, hi = ts[-2], ts[-1]
    while hi - lo > MERGE_TIME_TOL * max(1.0, hi):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if count_ridges(sampled(mid)) <= 2 else (mid, hi)
    return hi


def small_square_state(case, out, comm, log):
    """Checkpoint file of the steady halo in the square of edge 1/2 (cached)."""
    if case.cells % 4:
        raise ValueError("demo_merge needs cells divisible by 4 (the halos sit on the grid)")
    small = Case(geometry="square", extent=(0.5, 0.5), params=case.params, cells=case.cells,
                 degree=case.degree, vdegree=case.vdegree, steady=True, solver="newton", stability=False)
    key = hashlib.sha1(json.dumps(small.to_dict(), sort_keys=True).encode()).hexdigest()[:16]
    cached = os.path.join("results", "cache", f"small_square_{key}.h5")
    if os.path.exists(cached):
        log(f"demo_merge: small-square steady state from {cached}")
        return cached
    log("demo_merge: computing the steady halo of the square of edge 1/2")
    result = run(small, os.path.join(out, "small_square"), comm=comm, log=log)
    summary = result.summary
    if not result.found:
        raise RuntimeError(f"demo_merge: no steady state of the small square ({summary['status']}: "
                           f"{summary['message']})")
    if not summary["steady"]:  # an initial state: its checks are reported, the merge goes on
        log(f"demo_merge: the small square's steady state is {summary['status']} "
            f"({', '.join(summary['failed_checks'])}); used as the initial state all the same")
    if comm.rank == 0:
        os.makedirs(os.path.dirname(cached), exist_ok=True)
        src = latest_checkpoint(os.path.join(out, "small_square", "checkpoints"))
        shutil.copyfile(src, cached + ".tmp")
        os.replace(cached + ".tmp", cached)
    comm.barrier()
    return cached


def two_halos(path, e_b):
    """initial_state(model): two copies of the small steady state, boundary state elsewhere."""

    def initial_state(model):
        data = read_fields(path, model.comm)
        Q = model.Q
        n_all = Q.dofmap.index_map.size_local + Q.dofmap.index_map.num_ghosts
        x = Q.tabulate_dof_coordinates()[:n_all]
        eps = 1e-12
        for name, u, outside in (("A", model.A, 1.0), ("e", model.e, e_b)):
            values = np.full(n_all, outside)
            for x0 in (0.0, 0.5):
                inside = ((x[:, 0] >= x0 - eps) & (x[:, 0] <= x0 + 0.5 + eps)
                          & (x[:, 1] >= 0.25 - eps) & (x[:, 1] <= 0.75 + eps))
                local = x[inside] - np.array([x0, 0.25, 0.0])
                values[inside] = lookup(*data[name], local, f"(small square: {name})")[:, 0]
            u.x.array[:n_all] = values
        model.commit()

    return initial_state


def merge_run(case, out, comm=MPI.COMM_WORLD, log=print, observers=(), model=None, stop_after=MERGED_FOR,
              small=None):
    """One merge: the two-halo initial state of ``case`` evolved until merged
    for ``stop_after``; returns (MergeMonitor, the run's Result). ``model``,
    if given, is reused (nothing compiled again); ``small``, the small square's
    checkpoint, if already known."""
    small = small or small_square_state(case, out, comm, log)
    monitor = MergeMonitor(stop_after=stop_after)
    result = run(case, out, comm=comm, log=log, observers=[monitor, *observers],
                 initial_state=two_halos(small, case.params.e_b), model=model)
    return monitor, result


def merge_scene(case, out, comm=MPI.COMM_WORLD, log=print):
    """demo_merge (see there): the error-bar merge, the merge, the steady state after it."""
    small = small_square_state(case, out, comm, log)
    model, bar = None, None
    if case.rtol is not None:  # the error bar: the same merge, first, at twice the step or 8 x rtol
        loose = replace(case, output_interval=case.T, **({"dt": 2 * case.dt} if case.dt else {"rtol": 8 * case.rtol}))
        companion, other = merge_run(loose, os.path.join(out, "error_bar"), comm, log, stop_after=0.0, small=small)
        model, bar, other = other.model, companion.merge_time, other.summary
    frames = FrameWriter(out, FRAMES, title="demo_merge: A")
    monitor, merged = merge_run(case, out, comm, log, observers=[frames], model=model, small=small)
    summary = merged.summary
    # the merge time is an answer only when its run passed every check (time_error included), and
    # its error bar only when the companion run did too
    backed = summary["status"] == "completed"
    bar_backed = case.rtol is not None and other["status"] == "completed"
    error = (abs(monitor.merge_time - bar) / COMPANION_ERROR_RATIO
             if bar_backed and None not in (bar, monitor.merge_time) else None)
    if not backed:
        log(f"demo_merge: the merge run is {summary['status']} ({', '.join(summary['failed_checks'])}): its "
            f"merge time {monitor.merge_time} is not backed")
    elif case.rtol is not None and not bar_backed:
        log(f"demo_merge: the error-bar run is {other['status']} ({', '.join(other['failed_checks'])}): "
            f"no error bar")
    if monitor.merge_time is None:
        log(f"demo_merge: the halos did not merge by T = {summary['t_end']:g}")
    else:
        if error is not None:
            words = (f" +- {error:.2g} (the time stepping's error, from the same merge at "
                     f"{f'steps of at most {2 * case.dt:g}' if case.dt else f'rtol {8 * case.rtol:g}'}: {bar:.6g})")
        else:
            words = (" (backward Euler at fixed dT: no error estimate; give --rtol)" if case.rtol is None
                     else " (no error bar: the error-bar run is not backed)")
        log(f"demo_merge: the halos merged at T = {monitor.merge_time:.6g}{words}; "
            f"transient run {summary['status']}")
    # no eigenvalues here: the merged halo is demo_square's steady state, whose stability that
    # scene reports (at 82k unknowns they cost 4.5 s of this scene's 38 on 2 ranks)
    steady = replace(case, T=None, rtol=None, steady=True, solver="newton", stability=False)
    final = run(steady, os.path.join(out, "steady"), comm=comm, log=log, model=merged.model,
                observers=[FrameWriter(os.path.join(out, "steady"), title="demo_merge: steady A",
                                       at_start=False, final_name="A_steady.png")]).summary
    summary.update(merge_time=monitor.merge_time, merge_time_error=error, merge_time_companion=bar,
                   merge_status=summary["status"], merge_failed_checks=summary["failed_checks"],
                   merge_time_rtol=case.rtol, merge_time_max_step=case.dt, ridges_history=monitor.history,
                   merge_rule="first time at which at most 2 ridge crossings of A remain on y = 1/2 "
                              "(located within the step on the quadratic through the last three states)",
                   frames=[os.path.basename(p) for p in frames.paths],
                   steady_state={k: final[k] for k in ("status", "solver", "residual", "newton_iterations",
                                                        "peak_r", "peak_A", "center_A", "min_A", "message",
                                                        "solve_wall_s", "failed_checks")},
                   status=final["status"] if backed else summary["status"], steady=final["steady"] and backed)
    write_json(os.path.join(out, "summary.json"), summary, comm)
    if not final["steady"]:  # the merge time stands; the final state is reported for what it is (exit 3)
        log(f"demo_merge: the steady state after the merge is {final['status']}: {final['message']}")
    return summary


