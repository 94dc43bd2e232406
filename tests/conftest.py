"""Shared helpers. The suite runs serially and under
``mpirun -n 2 python -m mpi4py -m pytest`` (an exception then aborts all ranks)."""

import os
import subprocess
import sys

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS"):  # as dolfinx_halo does, before numpy loads
    os.environ.setdefault(_name, "1")

import pytest
from mpi4py import MPI

from dolfinx_halo.compat import quiet_jit_logging

quiet_jit_logging()

#: mpirun as root, and more ranks than cores (OpenMPI 4: OMPI_MCA_rmaps_base_oversubscribe;
#: OpenMPI 5 / PRRTE: PRTE_MCA_rmaps_default_mapping_policy)
MPIRUN_ENV = {"OMPI_ALLOW_RUN_AS_ROOT": "1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1",
              "OMPI_MCA_rmaps_base_oversubscribe": "1", "PRTE_MCA_rmaps_default_mapping_policy": ":oversubscribe"}
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
#: what an MPI singleton (this process's mpi4py, or the xdist controller's, inherited by its
#: workers) puts in the environment: a child mpirun that inherits it exits 1 with no output
SINGLETON_PREFIXES = ("PMIX_", "OMPI_MCA_ess", "OMPI_MCA_orte_", "OMPI_MCA_pmix", "OMPI_APP_CTX_")


def child_env(**extra):
    """The environment of a child process: this one's without the MPI singleton's variables,
    with MPIRUN_ENV and ``extra``."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(SINGLETON_PREFIXES)}
    return {**env, **MPIRUN_ENV, **extra}
PARALLEL = MPI.COMM_WORLD.size > 1


#: the files whose tests take longest, run first, longest first (over xdist workers a file stays on
#: one: started last, test_stress's 6 minutes were the suite's tail). Measured 2026-12-24 (--durations,
#: 2 workers): stress 242 s, crash 166, scenes_meshes 162, boundaries 115, scenes_radial 83, reproduction 79
LONGEST_FIRST = ("test_stress.py", "test_crash.py", "test_scenes_meshes.py", "test_boundaries.py",
                 "test_scenes_radial.py", "test_reproduction.py")


def pytest_collection_modifyitems(config, items):
    """The longest files first (LONGEST_FIRST); under mpirun: skip the tests that spawn their
    own processes (marker ``serial``) and those whose run under mpirun only repeats the serial
    one (marker ``one_process``, with its reason: formulas, COMM_SELF models); serially: skip the
    comparisons of all ranks with one (marker ``compares_ranks``)."""
    rank = {name: k for k, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(os.path.basename(str(item.fspath)), len(LONGEST_FIRST)))
    if not PARALLEL:  # a comparison of COMM_WORLD with COMM_SELF compares nothing on one rank
        for item in items:
            if "compares_ranks" in item.keywords:
                item.add_marker(pytest.mark.skip(reason="compares COMM_WORLD with COMM_SELF: it runs under mpirun"))
    if PARALLEL:
        skip = pytest.mark.skip(reason="serial-only test (spawns its own processes)")
        for item in items:
            if "serial" in item.keywords:
                item.add_marker(skip)
            elif (mark := item.get_closest_marker("one_process")) is not None:
                item.add_marker(pytest.mark.skip(reason=f"repeats the serial run: {mark.kwargs['reason']}"))


def run_cli(*args, ranks=1, cwd=None, timeout=600, env=None):
    """Run ``python -m dolfinx_halo ARGS`` (under mpirun when ranks > 1), with
    the environment variables ``env`` added."""
    cmd = [sys.executable, "-m", "dolfinx_halo", *map(str, args)]
    if ranks > 1:
        cmd = ["mpirun", "-n", str(ranks), *cmd]
    env = child_env(**(env or {}))
    return subprocess.run(cmd, capture_output=True, text=True, cwd=cwd, timeout=timeout, env=env)


@pytest.fixture
def tmp_out(tmp_path_factory):
    """A folder shared by all ranks (rank 0 makes it)."""
    comm = MPI.COMM_WORLD
    path = str(tmp_path_factory.mktemp("run")) if comm.rank == 0 else None
    return comm.bcast(path, root=0)


def run_main(*args, cwd=None):
    """``python -m dolfinx_halo ARGS`` in this process, for what the command line refuses
    before any run (its exit status is main's return): (status, stdout, stderr). The
    signal handlers and progress verbosity main sets are put back."""
    import contextlib
    import io
    import signal

    from dolfinx_halo.cli import main
    from dolfinx_halo.io import progress

    handlers = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    said, here = progress.verbosity(), os.getcwd()
    out, err = io.StringIO(), io.StringIO()
    try:
        os.chdir(cwd or here)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            status = main([str(a) for a in args])
    finally:
        os.chdir(here)
        progress.configure(said)
        for s, h in handlers.items():
            signal.signal(s, h)
    return status, out.getvalue(), err.getvalue()


def cli_profiles(args, folder, ranks=(1, 2)):
    """profile.csv of ``python -m dolfinx_halo ARGS --out ...`` run on each rank count."""
    from dolfinx_halo.io.files import read_csv

    profiles = {}
    for n in ranks:
        out = os.path.join(folder, f"np{n}")
        proc = run_cli(*args, "--out", out, ranks=n)
        assert proc.returncode == 0, proc.stderr
        profiles[n] = read_csv(os.path.join(out, "profile.csv"))
    return profiles
