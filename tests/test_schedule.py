"""The scheduler of the studies: every job once, the results in the jobs' order on every
rank, the same on any number of ranks (serially and under mpirun)."""

from mpi4py import MPI

from dolfinx_halo.schedule import last_scheduler, map_jobs


def test_every_job_runs_once_and_every_rank_gets_every_result():
    ran = []

    def work(j):
        ran.append(j)
        return j * j, MPI.COMM_WORLD.rank

    results = map_jobs(work, list(range(23)), cost=lambda j: j % 7)
    assert [r[0] for r in results] == [j * j for j in range(23)]
    everyone = sorted(j for part in MPI.COMM_WORLD.allgather(ran) for j in part)
    assert everyone == list(range(23))  # each exactly once, over all ranks
    size = MPI.COMM_WORLD.size
    assert last_scheduler() == "serial" if size == 1 else last_scheduler() in ("dynamic", "static")  # OpenMPI 4: dynamic
    if size > 1:
        assert len({r[1] for r in results}) == size  # every rank took some


def test_no_jobs():
    assert map_jobs(lambda j: j, []) == []
