"""One merge: the steady halo of the small droplet (a square of half the edge, or a
round droplet of radius 1/2; computed once, then from the user cache), two copies
of it side by side as the initial state, the
time-accurate run with a tracker that records what the observables need, and
the merged steady state by Newton from where the run ends."""

import os
from dataclasses import dataclass, replace
from typing import Any, Callable

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI

from ...case import Case
from ...driver.trackers import Tracker
from ...io import cache
from ...io.checkpoint import latest_checkpoint, read_fields
from ...simulation import run
from . import observables


def small_case(case) -> Case:
    """The Case of the small droplet whose steady halo demo_merge copies twice (the
    geometry's :meth:`~dolfinx_halo.geometry.base.Geometry.two_halos`)."""
    layout = case.geometry_object().two_halos()
    if layout is None:
        raise ValueError(f"demo_merge has no two-halo layout in the {case.geometry}")
    same_grid = layout["cells"] is None
    if same_grid and case.cells % 4:
        raise ValueError("demo_merge needs cells divisible by 4 (the halos sit on the grid)")
    return Case(geometry=layout["geometry"], extent=layout["extent"], params=case.params,
                cells=case.cells if same_grid else layout["cells"], degree=case.degree if same_grid else 1,
                vdegree=case.vdegree if same_grid else None, steady=True, solver="newton", stability=False,
                diagnose=False, refine="off" if same_grid else None)  # on the merge mesh's nodes (its own cells:
    # never refined), or on its own radial mesh


def small_state(case, out, comm, log) -> str:
    """Checkpoint file of the small droplet's steady halo (:func:`small_case`; from the
    user cache when it holds it)."""
    small = small_case(case)
    name = f"small_{small.geometry}"
    cached, shipped = cache.entry(name, small.to_dict()), cache.shipped(name, small.to_dict())
    if cached is not None and os.path.exists(cached):
        log(f"demo_merge: the small {small.geometry}'s steady state from the cache, {cached}")
        return cached
    if shipped is not None:
        log(f"demo_merge: the small {small.geometry}'s steady state as shipped with the package ({small.cells} cells)")
        return shipped
    log(f"demo_merge: computing the steady halo of the small {small.geometry} ({small.cells} cells)")
    folder = os.path.join(out, f"{name}_{small.cells}")  # one folder a resolution: its latest checkpoint is its own
    result = run(small, folder, comm=comm, log=log)
    if not result.found:
        raise RuntimeError(f"demo_merge: no steady state of the small {small.geometry} ({result.status}: "
                           f"{result.message})")
    if not result.steady:  # an initial state: its checks are reported, the merge goes on
        log(f"demo_merge: the small {small.geometry}'s steady state is {result.status} "
            f"({', '.join(result.failed_checks)}); used as the initial state all the same")
    source = latest_checkpoint(os.path.join(folder, "checkpoints")) if comm.rank == 0 else None
    if cached is not None and comm.rank == 0:
        cache.store(cached, source)
    return comm.bcast(source, root=0)


def two_halos(path, case) -> Callable[[Any], None]:
    """initial_state(model): two copies of the small steady state (checkpoint ``path``)
    where the geometry's layout puts them, the boundary state (A = 1, e = e_b)
    elsewhere: the stored values where the mesh has the small droplet's nodes (the
    square's crossed grid: exact on any number of ranks), else its field interpolated."""
    layout, small = case.geometry_object().two_halos(), small_case(case).geometry_object()
    e_b = case.params.e_b

    def initial_state(model) -> None:
        data = read_fields(path, model.comm)
        Q = model.Q
        n_all = Q.dofmap.index_map.size_local + Q.dofmap.index_map.num_ghosts
        x = Q.tabulate_dof_coordinates()[:n_all]
        for name, u, outside in (("A", model.A, 1.0), ("e", model.e, e_b)):
            values = np.full(n_all, outside)
            field = small.field_reader(data, name)
            for centre in layout["centres"]:
                local = x - np.asarray(centre) + small.centre_point
                inside = small.holds(local)
                values[inside] = field(local[inside])
            u.x.array[:n_all] = values
        model.commit()

    return initial_state


class MergeTracker(Tracker):
    """After every step: A's owned dofs (the relaxation time) and A at the mesh
    nodes on the line through the centre along x, x >= x_c (the centre event, the
    ridge count; exact for P1 where the line is a union of mesh edges: the square's
    grids, the cut lines of the sectors and meridians). ``stop`` once
    the centre event has passed by ``stop_after`` (if given)."""

    def __init__(self, stop_after=None):
        self.times, self.states, self.lines = [], [], []
        self.stop_after, self.event = stop_after, None

    def start(self, model, state) -> None:
        Q = model.Q
        n = Q.dofmap.index_map.size_local
        x = Q.tabulate_dof_coordinates()[:n]
        c = model.geometry.centre_point
        self.comm = model.comm
        on = np.all(np.isclose(x[:, 1:], c[None, 1:]), axis=1) & (x[:, 0] >= c[0] - 1e-12)
        self.on_line = np.flatnonzero(on)
        xs = np.concatenate(model.comm.allgather(x[self.on_line, 0]))
        self.order = np.argsort(xs, kind="stable")
        self.x = xs[self.order]
        # a mesh whose nodes do not line the axis (the whole 3D ball) has no line: no centre event
        self.centre = int(np.argmin(np.abs(self.x - c[0]))) if len(self.x) > 2 else None
        self.record(model, state)

    def record(self, model, state) -> None:
        n = model.Q.dofmap.index_map.size_local
        a = model.A.x.array[:n]
        self.times.append(state.t)
        self.states.append(a.copy())
        self.lines.append(np.concatenate(self.comm.allgather(a[self.on_line]))[self.order])

    def __call__(self, model, state):
        if state.final:
            return
        self.record(model, state)
        if self.stop_after is not None and self.centre is not None:
            if self.event is None:
                self.event = observables.centre_event(self.times[-3:], self.lines[-3:], self.centre)
            self.stop = self.event is not None and state.t >= self.event + self.stop_after

    def full_lines(self) -> list[np.ndarray]:
        """The lines mirrored about the centre: the whole line through both halos."""
        return [np.concatenate([line[:0:-1], line]) if self.x[0] <= self.x[self.centre] else line
                for line in self.lines]


def l1_norm(model, quadrature_degree=4) -> Callable[[np.ndarray], float]:
    """owned dofs of a field in A's space -> its L1 norm over the domain (collective;
    the quadrature follows |u| across the cells where u changes sign)."""
    u = fem.Function(model.Q)
    ops = model.ops
    form = fem.form(abs(u) * ops.J * ufl.dx(domain=model.mesh, metadata={"quadrature_degree": quadrature_degree}))
    n = model.Q.dofmap.index_map.size_local

    def l1(owned) -> float:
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
    steady_status: str | None
    transient: Any
    steady: Any
    h_min: float
    unknowns: int


def merge_run(case, out, comm=MPI.COMM_WORLD, log=print, mesh=None, observers=(), steady_observers=(),
              stop_after=None, small=None) -> Merge:
    """The two-halo state of ``case`` evolved to ``case.T`` (or, given
    ``stop_after``, until the centre event has passed by that much), then (without
    ``stop_after``) the merged steady state by Newton from where it ends (folder
    out/steady) for the relaxation time; the observables of a run whose checks
    all passed."""
    small = small or small_state(case, out, comm, log)
    tracker = MergeTracker(stop_after)
    transient = run(case, out, comm=comm, log=log, observers=[tracker, *observers],
                    initial_state=two_halos(small, case), mesh=mesh)
    model: Any  # the run's Model
    model, steady = transient.model, None
    if stop_after is None:
        # (on the run's own mesh: the relaxation compares A with it node by node)
        steady_case = replace(case, T=None, rtol=None, steady=True, solver="newton", stability=False, refine="off")
        steady = run(steady_case, os.path.join(out, "steady"), comm=comm, log=log, model=model,
                     observers=steady_observers)
    backed = transient.status == "completed"
    relax = None
    if backed and steady is not None and steady.steady:
        A_inf = model.A.x.array[:model.Q.dofmap.index_map.size_local].copy()
        relax = observables.relaxation_time(tracker.times, tracker.states, A_inf, l1_norm(model))
    lined = backed and tracker.centre is not None
    centre = observables.centre_event(tracker.times, tracker.lines, tracker.centre) if lined else None
    ridge = observables.ridge_merge_time(tracker.times, tracker.full_lines()) if lined else None
    return Merge(case.cells, relax, centre, ridge, transient.status, steady.status if steady else None,
                 transient, steady, model.h_min(), sum(model.num_dofs.values()))
