"""Independent jobs dealt to the ranks as they come free: one scheduler for the studies.

:func:`map_jobs` runs ``work(job)`` for every job on some rank (each job on that rank's
own COMM_SELF objects, so its answer does not depend on which rank runs it or how many
there are) and returns every result, in the jobs' order, on every rank. The next job
goes to the rank that finishes first: a shared counter on rank 0 (an MPI window, each
rank taking the next index by an atomic fetch-and-add), the costliest first where
``cost`` says what a job costs. Where the MPI library offers no such window (it is
checked once, collectively) the jobs are dealt before they start instead: longest
first, each to the least-loaded rank (``scheduler`` in :func:`last_scheduler` says
which was used). Jobs that share one mesh over several ranks (the merge families'
runs) are dealt to groups of ranks before they start, the groups sized by the jobs'
costs (:func:`plan_groups`, :func:`split_groups`).
"""

from typing import Any, Callable, Sequence

import numpy as np
from mpi4py import MPI

_USED: dict[str, str | None] = {"scheduler": None}


def last_scheduler() -> str | None:
    """'dynamic' or 'static': how the last :func:`map_jobs` dealt its jobs."""
    return _USED["scheduler"]


def map_jobs(work: Callable[[Any], Any], jobs: Sequence, comm=MPI.COMM_WORLD,
             cost: Callable[[Any], float] | None = None) -> list:
    """[work(job) for job in jobs], each job run once on one rank, the results on every rank."""
    order = list(range(len(jobs)))
    if cost is not None:  # the costliest first (stable: ties keep the jobs' order)
        costs = [float(cost(j)) for j in jobs]
        order.sort(key=lambda i: -costs[i])
    if comm.size == 1:
        _USED["scheduler"] = "serial"
        return [work(jobs[i]) for i in range(len(jobs))]
    counter = _counter(comm)
    done = {}
    if counter is not None:
        _USED["scheduler"] = "dynamic"
        while True:
            k = counter.next()
            if k >= len(order):
                break
            done[order[k]] = work(jobs[order[k]])
        counter.free()
    else:
        _USED["scheduler"] = "static"
        for i in _dealt(order, None if cost is None else costs, comm.size)[comm.rank]:
            done[i] = work(jobs[i])
    results = {}
    for part in comm.allgather(done):
        results.update(part)
    return [results[i] for i in range(len(jobs))]


def _dealt(order, costs, size):
    """Each rank's jobs: in ``order``, each to the least-loaded rank (every job costs 1 unknown)."""
    load, mine = [0.0] * size, [[] for _ in range(size)]
    for i in order:
        r = int(np.argmin(load))
        mine[r].append(i)
        load[r] += 1.0 if costs is None else costs[i]
    return mine


class _Counter:
    """A shared integer on rank 0, taken by atomic fetch-and-add."""

    def __init__(self, comm):
        self.comm = comm
        size = MPI.INT64_T.Get_size()
        self.win = MPI.Win.Allocate(size if comm.rank == 0 else 0, size, comm=comm)
        if comm.rank == 0:
            self.win.Lock(0)
            self.win.Put(np.zeros(1, dtype=np.int64), 0)
            self.win.Unlock(0)
        comm.Barrier()

    def next(self) -> int:
        one, old = np.ones(1, dtype=np.int64), np.zeros(1, dtype=np.int64)
        self.win.Lock(0)
        self.win.Fetch_and_op(one, old, 0, op=MPI.SUM)
        self.win.Unlock(0)
        return int(old[0])

    def free(self) -> None:
        self.comm.Barrier()
        self.win.Free()


def _counter(comm):
    """A working shared counter, or None (collective: every rank takes one index, and the
    indices must be 0 .. size - 1, else the library's windows are not used)."""
    counter, ok = None, False
    try:
        counter = _Counter(comm)
        ok = sorted(comm.allgather(counter.next())) == list(range(comm.size))
        counter.free()
    except (MPI.Exception, NotImplementedError):
        ok = False
    return _Counter(comm) if comm.allreduce(ok, op=MPI.LAND) else None


def plan_groups(weights: Sequence[float], size: int, scaling: float) -> tuple[list[int], list[int]]:
    """(group sizes, the group of each job) for jobs of relative cost ``weights``
    (costliest first) on ``size`` ranks: for each number of groups g up to
    min(size, jobs), the jobs dealt to g groups longest first, each to the least
    loaded, and the spare ranks one by one to the group that would finish last
    (a group of p ranks runs p^scaling times faster); the g whose last group
    finishes first (ties: more groups)."""
    best = None
    for g in range(1, min(size, len(weights)) + 1):
        load, where = [0.0] * g, []
        for w in weights:
            i = min(range(g), key=lambda k: load[k])
            load[i] += w
            where.append(i)
        sizes = [1] * g
        for _ in range(size - g):
            sizes[max(range(g), key=lambda k: load[k] / sizes[k] ** scaling)] += 1
        finish = max(load[k] / sizes[k] ** scaling for k in range(g))
        if best is None or finish <= best[0] * (1 + 1e-12):
            best = (finish, sizes, where)
    assert best is not None  # (g = 1 is always tried)
    return best[1], best[2]


def split_groups(weights: Sequence[float], comm, scaling: float) -> tuple[MPI.Comm, list[int]]:
    """(my group's communicator, the indices of my group's jobs): the ranks of ``comm``
    split into the groups of :func:`plan_groups` (the caller frees the communicator)."""
    sizes, where = plan_groups(weights, comm.size, scaling)
    mine = int(np.searchsorted(np.cumsum(sizes), comm.rank, side="right"))
    return comm.Split(mine, comm.rank), [i for i, g in enumerate(where) if g == mine]
