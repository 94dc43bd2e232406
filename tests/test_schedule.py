"""The scheduler of the studies: every job once, the results in the jobs' order on every
rank, the same on any number of ranks (serially and under mpirun)."""

import json
import subprocess
import sys

import pytest
from mpi4py import MPI

from conftest import child_env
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


SWEEP_SCRIPT = """
import json, sys
from mpi4py import MPI
from dolfinx_halo.case import Case
from dolfinx_halo.parameters import Parameters
from dolfinx_halo.studies.sweep import sweep
points = [Parameters(alpha=0.1, Gamma=G, V0=1.0) for G in (0.4, 1.0, 2.5, 10.0, 0.7)]
case = Case(geometry="sphere", cells=30, steady=True, params=points[0], diagnose=False)
found = sweep(case, points, chains=[[0, 1], [2, 3], [4]])
if MPI.COMM_WORLD.rank == 0:
    print(json.dumps([[r.peak_A, r.centre_A, r.steps, r.how] for r in found]))
"""


@pytest.mark.serial
def test_a_sweep_is_the_same_on_one_and_on_four_ranks(tmp_path):
    """Its paths dealt by the scheduler to 1 and to 4 ranks (oversubscribed): the same states,
    found the same way."""
    script = tmp_path / "sweep.py"
    script.write_text(SWEEP_SCRIPT)
    answers = []
    for ranks in (1, 4):
        done = subprocess.run(["mpirun", "-n", str(ranks), sys.executable, str(script)], capture_output=True,
                              text=True, timeout=600, env=child_env())
        assert done.returncode == 0, done.stderr[-2000:]
        answers.append(json.loads(done.stdout.strip().splitlines()[-1]))
    assert answers[0] == answers[1]
