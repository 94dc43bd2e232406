"""demo_merge: two steady halos side by side in the unit square merge into one (Fig. 6).

1. The steady halo of a square of edge 1/2 by Newton (alpha = 0.1, Gamma = 2.5, V0 = 1,
   M = B = 0, nu = 1), computed in the same run or read from results/cache
   (keyed by parameters and resolution).
2. Initial state of the unit square: copies of it on [0, 1/2] x [1/4, 3/4] and
   [1/2, 1] x [1/4, 3/4]; in the rest of the square, the boundary state A = 1,
   e = e_b (newly assembled, unstrained network). The meshes are the same
   crossed grids, so the copies are exact on any number of ranks.
3. The unit square evolves time-accurately (Courant number 1) until the halos
   have merged and MERGED_FOR more time has passed (at most to T).
4. The steady state of the merged halo by Newton from there (folder steady/):
   the time loop after the merge would only be a slow search for it.

Merge time: along the midline y = 1/2, the two halos are four ridge crossings
(maxima of A with a prominence above 2 % of the range of A there); the merge
time is the first monitored time (every 0.05) at which at most two remain, the
two sides of the single halo. Writes the run files, PNG frames A_T*.png,
steady/ (the final steady state, A_steady.png) and summary.json with
merge_time and the steady state's facts (status, peak, residual; its
stability is demo_square's, the same state).
"""

import hashlib
import json
import os
import shutil
from dataclasses import replace

import numpy as np
from mpi4py import MPI

from dolfinx_halo.checkpoint import latest_checkpoint, lookup, read_fields
from dolfinx_halo.evaluation import PointEvaluator
from dolfinx_halo.output import FrameWriter, OutputSchedule, write_json
from dolfinx_halo.parameters import Parameters
from dolfinx_halo.simulation import Case, run_case

SCENE = Case(
    geometry="square",
    params=Parameters(alpha=0.1, Gamma=2.5, V0=1.0, M=0.0, B=0.0, nu=1.0),
    cells=64,  # per unit length: 32 across each small square; a multiple of 4
    T=20.0,  # time-accurate up to the merge (+ MERGED_FOR), at most to T
    cfl=1.0,
    output_interval=0.25,
)

QUICK = {"cells": 16}
#: how long the time loop goes on after the merge
MERGED_FOR = 0.5

FRAMES = (0.0, 0.5, 1.0, 2.0, 4.0, 8.0)
MONITOR_INTERVAL = 0.05


def count_ridges(values, rel_prominence=0.02):
    """Number of interior local maxima of a sampled line whose prominence is
    above ``rel_prominence`` times the range of the values."""
    v = np.asarray(values)
    threshold = rel_prominence * (v.max() - v.min())
    count = 0
    for i in range(1, len(v) - 1):
        if not (v[i] > v[i - 1] and v[i] >= v[i + 1]):
            continue
        left = v[:i][::-1]
        right = v[i + 1:]
        higher_l = np.flatnonzero(left > v[i])
        higher_r = np.flatnonzero(right > v[i])
        lmin = left[: higher_l[0]].min() if higher_l.size else left.min()
        rmin = right[: higher_r[0]].min() if higher_r.size else right.min()
        if v[i] - max(lmin, rmin) > threshold:
            count += 1
    return count


class MergeMonitor:
    """Observer: counts ridge crossings of A along y = 1/2 on a schedule; sets
    ``stop`` once the halos have been merged for ``stop_after`` (if given)."""

    def __init__(self, interval=MONITOR_INTERVAL, samples=401, stop_after=None):
        x = np.linspace(0.0, 1.0, samples)[1:-1]
        self.points = np.column_stack([x, np.full_like(x, 0.5), np.zeros_like(x)])
        self.schedule = OutputSchedule(interval)
        self.history = []  # (t, ridges)
        self.merge_time = None
        self.evaluator = None  # made at the start, once the mesh exists
        self.stop_after, self.stop = stop_after, False

    def measure(self, model, t):
        A = self.evaluator({"A": model.A})["A"][:, 0]
        ridges = count_ridges(A)
        self.history.append((t, ridges))
        if self.merge_time is None and ridges <= 2 and self.history[0][1] > 2:
            self.merge_time = t
        if self.stop_after is not None and self.merge_time is not None:
            self.stop = t >= self.merge_time + self.stop_after - 1e-9

    def start(self, model, state):
        self.evaluator = PointEvaluator(model.mesh, self.points)
        self.measure(model, state.t)

    def __call__(self, model, state):
        if self.schedule.due(state.t) or state.final:
            self.measure(model, state.t)


def small_square_state(case, out, comm, log):
    """Checkpoint file of the steady halo in the square of edge 1/2 (cached)."""
    small = Case(geometry="square", extent=(0.5, 0.5), params=case.params, cells=case.cells,
                 degree=case.degree, vdegree=case.vdegree, steady=True, solver="newton", stability=False)
    key = hashlib.sha1(json.dumps(small.to_dict(), sort_keys=True).encode()).hexdigest()[:16]
    cached = os.path.join("results", "cache", f"small_square_{key}.h5")
    if os.path.exists(cached):
        log(f"demo_merge: small-square steady state from {cached}")
        return cached
    log("demo_merge: computing the steady halo of the square of edge 1/2")
    summary = run_case(small, os.path.join(out, "small_square"), comm=comm, log=log)
    if not summary.result.found:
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


def run(case, out, comm=MPI.COMM_WORLD, log=print):
    if case.cells % 4:
        raise ValueError("demo_merge needs cells divisible by 4 (the halos sit on the grid)")
    small = small_square_state(case, out, comm, log)
    monitor = MergeMonitor(stop_after=MERGED_FOR)
    frames = FrameWriter(out, FRAMES, title="demo_merge: A")
    summary = run_case(case, out, comm=comm, log=log, observers=[monitor, frames],
                       initial_state=two_halos(small, case.params.e_b))
    if monitor.merge_time is None:
        log(f"demo_merge: the halos did not merge by T = {summary['t_end']:g}")
    log(f"demo_merge: merged at T = {monitor.merge_time}; the steady state by Newton from T = "
        f"{summary['t_end']:.4g}")
    # no eigenvalues here: the merged halo is demo_square's steady state, whose stability that
    # scene reports (at 82k unknowns they cost 4.5 s of this scene's 38 on 2 ranks)
    steady = replace(case, T=None, steady=True, solver="newton", stability=False)
    final = run_case(steady, os.path.join(out, "steady"), comm=comm, log=log, model=summary.model,
                     observers=[FrameWriter(os.path.join(out, "steady"), title="demo_merge: steady A",
                                            at_start=False, final_name="A_steady.png")])
    summary.update(merge_time=monitor.merge_time, ridges_history=monitor.history,
                   merge_rule="first time at which at most 2 ridge crossings of A remain on y = 1/2",
                   frames=[os.path.basename(p) for p in frames.paths],
                   steady_state={k: final[k] for k in ("status", "solver", "residual", "newton_iterations",
                                                        "peak_r", "peak_A", "center_A", "min_A", "message",
                                                        "solve_wall_s", "failed_checks")},
                   status=final["status"], steady=final["steady"])
    write_json(os.path.join(out, "summary.json"), summary, comm)
    if not final["steady"]:  # the merge time stands; the final state is reported for what it is (exit 3)
        log(f"demo_merge: the steady state after the merge is {final['status']}: {final['message']}")
    return summary
