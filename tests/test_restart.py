"""Checkpoints and `resume`: a resumed run equals an uninterrupted one (to
round-off on the same ranks, to solver tolerance on others), and a half-written
checkpoint is never taken for the newest."""

import json
import os
import shutil

import numpy as np
import pytest
from mpi4py import MPI

from conftest import run_cli
from dolfinx_halo.io.checkpoint import latest_checkpoint
from dolfinx_halo.io.files import read_csv
from dolfinx_halo.parameters import Parameters
from dolfinx_halo import Case, resume, run


def quiet(*args, **kwargs):
    pass


def case(T, geometry="square"):
    return Case(geometry=geometry, params=Parameters(alpha=0.1, Gamma=2.5, V0=1.0, M=0.5), cells=12,
                T=T, checkpoint_interval=0.25)


@pytest.fixture
def tight_transport_solves():
    """Iterative transport solves to rtol 1e-14. With the default 1e-9, a round-off
    difference (MUMPS' parallel solves are not bitwise reproducible) can change
    where GMRES stops, and two runs then differ at the 1e-9 solver tolerance."""
    from petsc4py import PETSc

    opts = PETSc.Options()
    keys = ("halo_A_ksp_rtol", "halo_e_ksp_rtol")
    for key in keys:
        opts[key] = 1e-14
    yield
    for key in keys:
        opts.delValue(key)


@pytest.mark.parametrize("geometry", ["square", "sphere"])
def test_resumed_run_equals_uninterrupted_run(tmp_out, geometry, tight_transport_solves):
    full, part = os.path.join(tmp_out, "full"), os.path.join(tmp_out, "part")
    run(case(1.0, geometry), full, log=quiet)
    run(case(0.5, geometry), part, log=quiet)
    summary = resume(part, T=1.0, log=quiet).summary
    assert summary["steps"] == json.load(open(os.path.join(full, "summary.json")))["steps"]
    if MPI.COMM_WORLD.rank == 0:
        a, b = read_csv(os.path.join(full, "profile.csv")), read_csv(os.path.join(part, "profile.csv"))
        for key in ("A", "e", "V"):
            assert np.allclose(a[key], b[key], rtol=1e-12, atol=1e-13), (key, np.max(np.abs(a[key] - b[key])))


def test_half_written_checkpoint_is_never_the_newest(tmp_out):
    folder = os.path.join(tmp_out, "run")
    run(case(0.5), folder, log=quiet)
    checkpoints = os.path.join(folder, "checkpoints")
    newest = latest_checkpoint(checkpoints)
    assert newest.endswith("ckpt_00000006.h5")
    MPI.COMM_WORLD.barrier()
    if MPI.COMM_WORLD.rank == 0:  # a writer killed mid-write leaves only a .tmp file
        with open(os.path.join(checkpoints, "ckpt_00000099.h5.tmp"), "wb") as f:
            f.write(b"\x89HDF\r\n truncated")
    MPI.COMM_WORLD.barrier()
    assert latest_checkpoint(checkpoints) == newest
    summary = resume(folder, T=0.75, log=quiet).summary
    assert np.isclose(summary["t_end"], 0.75) and summary["steps"] == 9


@pytest.mark.slow
@pytest.mark.serial
def test_checkpoint_from_two_ranks_restarts_on_one_and_two(tmp_path):
    common = ["solve", "--geometry", "square", "--alpha", "0.1", "--cells", "12", "--checkpoint-interval", "0.25"]
    assert run_cli(*common, "--T", "1", "--out", tmp_path / "full").returncode == 0
    proc = run_cli(*common, "--T", "0.5", "--out", tmp_path / "part", ranks=2)
    assert proc.returncode == 0, proc.stderr
    reference = read_csv(tmp_path / "full" / "profile.csv")
    for ranks in (1, 2):
        copy = tmp_path / f"resume{ranks}"
        shutil.copytree(tmp_path / "part", copy)
        proc = run_cli("resume", copy, "--T", "1", ranks=ranks)
        assert proc.returncode == 0, proc.stderr
        profile = read_csv(copy / "profile.csv")
        for key in ("A", "e", "V"):
            assert np.allclose(profile[key], reference[key], rtol=1e-6, atol=1e-7), (ranks, key)


def test_checkpoint_carries_the_step_in_use_and_resume_continues_with_it(tmp_out):
    """A pseudo-time steady search halves its step (failed certificate, stall);
    the final checkpoint records the step in use (summary dt_final), not the
    first one, and `resume` reads it back."""
    import h5py

    from dolfinx_halo.io.checkpoint import read_checkpoint
    from dolfinx_halo.geometry import get_geometry
    from dolfinx_halo.model import Model

    folder = os.path.join(tmp_out, "steady")
    c = Case(geometry="sphere", params=Parameters(alpha=0.1, Gamma=2.5, V0=1.0), cells=40, steady=True,
             solver="pseudo-time", cfl=64.0, tol=1e-7)
    summary = run(c, folder, log=quiet).summary
    assert summary["steady"] and summary["dt_final"] < summary["dt"]  # the step was halved
    path = latest_checkpoint(os.path.join(folder, "checkpoints"))
    if MPI.COMM_WORLD.rank == 0:
        with h5py.File(path) as h5:
            assert np.isclose(h5.attrs["dt"], summary["dt_final"])
    model = Model(get_geometry("sphere"), c.params, 40)
    _, _, dt = read_checkpoint(model, path)
    assert np.isclose(dt, summary["dt_final"])


def test_a_newton_run_resumes_from_its_checkpoint(tmp_out):
    """`resume` of a finished run says it is finished; of a steady Newton run
    killed before its summary (here: summary.json removed) it starts Newton from
    the checkpoint (already converged: no PTC) and writes its answer anew."""
    from dolfinx_halo.io.runfolder import FolderError

    folder = os.path.join(tmp_out, "newton")
    c = Case(geometry="sphere", params=Parameters(alpha=0.1, Gamma=2.5, V0=1.0), cells=40, steady=True)
    first = run(c, folder, log=quiet).summary
    with pytest.raises(FolderError, match="is finished"):
        resume(folder, log=quiet)
    MPI.COMM_WORLD.barrier()
    if MPI.COMM_WORLD.rank == 0:
        os.remove(os.path.join(folder, "summary.json"))
    MPI.COMM_WORLD.barrier()
    again = resume(folder, log=quiet).summary
    assert first["steady"] and again["steady"] and again["solver"] == "newton"
    assert "PTC" not in again["message"] and again["newton_iterations"] <= 2
    assert np.isclose(again["peak_A"], first["peak_A"], rtol=1e-10)
