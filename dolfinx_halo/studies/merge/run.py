"""One merge: the steady halo of a square of edge 1/2 (computed once, then from
the user cache), two copies of it side by side as the initial state, the
time-accurate run with a tracker that records what the observables need, and
the merged steady state by Newton from where the run ends."""

import os
from dataclasses import dataclass, replace

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI

from ...case import Case
from ...driver.trackers import Tracker
from ...evaluation import triangle_interpolator
from ...io import cache
from ...io.checkpoint import latest_checkpoint, lookup, read_fields
from ...simulation import run
from . import observables


def small_square_state(case, out, comm, log):
    """Checkpoint file of the steady halo in the square of edge 1/2 at the case's
    cells (from the user cache when it holds it)."""
    if case.cells % 4:
        raise ValueError("demo_merge needs cells divisible by 4 (the halos sit on the grid)")
    small = Case(geometry="square", extent=(0.5, 0.5), params=case.params, cells=case.cells,
                 degree=case.degree, vdegree=case.vdegree, steady=True, solver="newton", stability=False,
                 diagnose=False)  # an initial state on the merge mesh's nodes: at these cells, or none
    cached = cache.entry("small_square", small.to_dict())
    if cached is not None and os.path.exists(cached):
        log(f"demo_merge: small-square steady state from the cache, {cached}")
        return cached
    log(f"demo_merge: computing the steady halo of the square of edge 1/2 ({case.cells} cells)")
    result = run(small, os.path.join(out, "small_square"), comm=comm, log=log)
    if not result.found:
        raise RuntimeError(f"demo_merge: no steady state of the small square ({result.status}: {result.message})")
    if not result.steady:  # an initial state: its checks are reported, the merge goes on
        log(f"demo_merge: the small square's steady state is {result.status} "
            f"({', '.join(result.failed_checks)}); used as the initial state all the same")
    source = latest_checkpoint(os.path.join(out, "small_square", "checkpoints")) if comm.rank == 0 else None
    if cached is not None and comm.rank == 0:
        cache.store(cached, source)
    return comm.bcast(source, root=0)


def two_halos(path, e_b):
    """initial_state(model): two copies of the small steady state on [0, 1/2] x
    [1/4, 3/4] and [1/2, 1] x [1/4, 3/4], the boundary state (A = 1, e = e_b)
    elsewhere: the stored values where the mesh has the small square's nodes (the
    same crossed grid: exact on any number of ranks), else its P1 field interpolated."""

    def initial_state(model):
        data = read_fields(path, model.comm)
        Q = model.Q
        n_all = Q.dofmap.index_map.size_local + Q.dofmap.index_map.num_ghosts
        x = Q.tabulate_dof_coordinates()[:n_all]
        eps = 1e-12
        for name, u, outside in (("A", model.A, 1.0), ("e", model.e, e_b)):
            values = np.full(n_all, outside)
            field = _small_field(data, name)
            for x0 in (0.0, 0.5):
                inside = ((x[:, 0] >= x0 - eps) & (x[:, 0] <= x0 + 0.5 + eps)
                          & (x[:, 1] >= 0.25 - eps) & (x[:, 1] <= 0.75 + eps))
                values[inside] = field(x[inside] - np.array([x0, 0.25, 0.0]))
            u.x.array[:n_all] = values
        model.commit()

    return initial_state


def _small_field(data, name):
    """points -> the small square's field ``name``: its stored dof values where the
    points are its dofs, else its P1 interpolant on its mesh."""
    x_stored, values = data[name]
    vertices, cells = data["mesh"]

    def field(points):
        try:
            return lookup(x_stored, values, points)[:, 0]
        except ValueError:  # not the small square's nodes: a refined mesh
            at_vertices = lookup(x_stored, values, vertices)[:, 0]
            return triangle_interpolator(vertices, cells, at_vertices)(points)

    return field


class MergeTracker(Tracker):
    """After every step: A's owned dofs (the relaxation time) and A at the mesh
    nodes on the line y = y_c through the centre, x >= x_c (the centre event, the
    ridge count; exact for P1: the line is a union of mesh edges). ``stop`` once
    the centre event has passed by ``stop_after`` (if given)."""

    def __init__(self, stop_after=None):
        self.times, self.states, self.lines = [], [], []
        self.stop_after, self.event = stop_after, None

    def start(self, model, state):
        Q = model.Q
        n = Q.dofmap.index_map.size_local
        x = Q.tabulate_dof_coordinates()[:n]
        cx, cy = model.geometry.centre_point[:2]
        self.comm = model.comm
        self.on_line = np.flatnonzero(np.isclose(x[:, 1], cy) & (x[:, 0] >= cx - 1e-12))
        xs = np.concatenate(model.comm.allgather(x[self.on_line, 0]))
        self.order = np.argsort(xs, kind="stable")
        self.x = xs[self.order]
        self.centre = int(np.argmin(np.abs(self.x - cx)))
        self.record(model, state)

    def record(self, model, state):
        n = model.Q.dofmap.index_map.size_local
        a = model.A.x.array[:n]
        self.times.append(state.t)
        self.states.append(a.copy())
        self.lines.append(np.concatenate(self.comm.allgather(a[self.on_line]))[self.order])

    def __call__(self, model, state):
        if state.final:
            return
        self.record(model, state)
        if self.stop_after is not None:
            if self.event is None:
                self.event = observables.centre_event(self.times[-3:], self.lines[-3:], self.centre)
            self.stop = self.event is not None and state.t >= self.event + self.stop_after

    def full_lines(self):
        """The lines mirrored about the centre: the whole line through both halos."""
        return [np.concatenate([line[:0:-1], line]) if self.x[0] <= self.x[self.centre] else line
                for line in self.lines]


def l1_norm(model, quadrature_degree=4):
    """owned dofs of a field in A's space -> its L1 norm over the domain (collective;
    the quadrature follows |u| across the cells where u changes sign)."""
    u = fem.Function(model.Q)
    ops = model.ops
    form = fem.form(abs(u) * ops.J * ufl.dx(domain=model.mesh, metadata={"quadrature_degree": quadrature_degree}))
    n = model.Q.dofmap.index_map.size_local

    def l1(owned):
        u.x.array[:n] = owned
        u.x.scatter_forward()
        return model.comm.allreduce(fem.assemble_scalar(form), op=MPI.SUM)

    return l1


@dataclass
class Merge:
    """One merge run's observables (None where not found or not backed) and its Results."""

    cells: int
    relaxation_time: float | None
    centre_event: float | None
    ridge_merge_time: float | None
    status: str
    steady_status: str
    transient: object
    steady: object
    h_min: float
    unknowns: int


def merge_run(case, out, comm=MPI.COMM_WORLD, log=print, mesh=None, observers=(), steady_observers=(),
              stop_after=None, small=None):
    """The two-halo state of ``case`` evolved to ``case.T`` (or, given
    ``stop_after``, until the centre event has passed by that much), then (without
    ``stop_after``) the merged steady state by Newton from where it ends (folder
    out/steady) for the relaxation time; the observables of a run whose checks
    all passed."""
    small = small or small_square_state(case, out, comm, log)
    tracker = MergeTracker(stop_after)
    transient = run(case, out, comm=comm, log=log, observers=[tracker, *observers],
                    initial_state=two_halos(small, case.params.e_b), mesh=mesh)
    model, steady = transient.model, None
    if stop_after is None:
        steady_case = replace(case, T=None, rtol=None, steady=True, solver="newton", stability=False)
        steady = run(steady_case, os.path.join(out, "steady"), comm=comm, log=log, model=model,
                     observers=steady_observers)
    backed = transient.status == "completed"
    relax = None
    if backed and steady is not None and steady.steady:
        A_inf = model.A.x.array[:model.Q.dofmap.index_map.size_local].copy()
        relax = observables.relaxation_time(tracker.times, tracker.states, A_inf, l1_norm(model))
    centre = observables.centre_event(tracker.times, tracker.lines, tracker.centre) if backed else None
    ridge = observables.ridge_merge_time(tracker.times, tracker.full_lines()) if backed else None
    return Merge(case.cells, relax, centre, ridge, transient.status, steady.status if steady else None,
                 transient, steady, model.h_min(), sum(model.num_dofs.values()))
