"""Every answer carries its evidence (dolfinx_halo.driver.checks): the statuses, the
checks and their fixes, refinement, the step guard and checked direct solves,
on the cases that used to be certified while wrong."""

import json
import os
from dataclasses import replace

import numpy as np
import pytest
from mpi4py import MPI

from conftest import run_cli
from dolfinx_halo.driver import run_strategy
from dolfinx_halo.geometry import get_geometry
from dolfinx_halo.model import Model
from dolfinx_halo.parameters import Parameters

CORNER = ["--geometry", "sphere", "--cells", "40", "--steady", "--alpha", "0.1", "--Gamma", "10", "--V0", "0.03"]


def summary_of(out):
    with open(out / "summary.json") as f:
        return json.load(f)


@pytest.mark.serial
def test_boundary_layer_corner_is_resolved_to_the_exact_balance(tmp_path):
    """demo_phase's corner (Gamma 10, V0 0.03: a layer of 0.003 against h = 0.025)
    was certified with mean A 0.097 against the exact 3 V0 / Gamma = 0.009. The
    default (graded) mesh is graded toward R = 1 for the layer: right to 1 % on the
    cells asked; the uniform mesh is refined until its checks pass, and right to 1 %;
    without refinement it is unresolved, with the layer's fix."""
    proc = run_cli("solve", *CORNER, "--out", tmp_path / "graded")
    assert proc.returncode == 0, proc.stderr
    s = summary_of(tmp_path / "graded")
    assert s["status"] == "steady" and s["cells"] == 40 and s["mesh"] == "graded"
    assert abs(s["mean_A"] / (3 * 0.03 / 10) - 1) < 0.01
    assert all(c["ok"] for c in s["checks"].values())
    assert s["checks"]["layer"]["value"] >= 16 - 1e-9  # cells across the layer: EDGE_RESOLUTION * 40

    proc = run_cli("solve", *CORNER, "--mesh", "uniform", "--out", tmp_path / "auto")
    assert proc.returncode == 0, proc.stderr
    s = summary_of(tmp_path / "auto")
    assert s["status"] == "steady" and s["cells"] > 40 and s["cells_asked"] == 40
    assert abs(s["mean_A"] / (3 * 0.03 / 10) - 1) < 0.01
    assert all(c["ok"] for c in s["checks"].values())
    assert s["refinements"][0]["cells"] == 40 and "layer" in s["refinements"][0]["failed_checks"]

    proc = run_cli("solve", *CORNER, "--mesh", "uniform", "--refine", "off", "--out", tmp_path / "off")
    assert proc.returncode == 3
    s = summary_of(tmp_path / "off")
    assert s["status"] == "unresolved" and not s["steady"] and "layer" in s["failed_checks"]
    assert "--cells >=" in s["checks"]["layer"]["fix"]
    assert "UNRESOLVED" in proc.stdout and '"status": "unresolved"' in proc.stdout.splitlines()[-2]  # JSON
    assert proc.stdout.splitlines()[-1].startswith("no answer: unresolved (failed checks: ")  # in words


@pytest.mark.serial
@pytest.mark.parametrize("args, check", [
    (["--T", "50", "--dt", "10", "--alpha", "1", "--Gamma", "0.5", "--V0", "2"], "positivity"),  # A = +-4.7e8
    (["--T", "20", "--dt", "10"], "time_step"),  # the halo parameters: peak 9.6 against 1.49
])
def test_fixed_step_garbage_is_stopped_with_a_clear_line(tmp_path, args, check):
    proc = run_cli("solve", "--geometry", "sphere", "--cells", "40", *args, "--out", tmp_path)
    assert proc.returncode == 3, proc.stdout
    s = summary_of(tmp_path)
    assert s["status"] == "unresolved" and check in s["failed_checks"]
    assert "--dt" in s["message"] and s["t_end"] <= float(args[1])  # stopped at the first bad step, or too few
    assert "UNRESOLVED (transient)" in proc.stdout


@pytest.mark.serial
def test_a_wrong_direct_solver_option_is_caught(tmp_path):
    proc = run_cli("solve", "--geometry", "sphere", "--cells", "40", "--T", "1", "--out", tmp_path,
                   "--", "-halo_V_pc_type", "jacobi")
    assert proc.returncode == 3
    assert "no solution" in proc.stderr and "halo_V_" in proc.stderr and "Traceback" not in proc.stderr


@pytest.mark.one_process(reason="COMM_SELF models only")
def test_checks_of_the_halo_pass_and_name_their_values():
    model = Model(get_geometry("sphere"), Parameters(alpha=0.1, Gamma=2.5, V0=1.0), 100, comm=MPI.COMM_SELF)
    result = run_strategy(model, "newton", stability=False)
    assert result.status == "steady" and result.found
    assert {"finite", "positivity", "layer", "oscillation", "residual", "balance_A", "balance_e"} <= \
        set(result.checks)
    # the balance of A to 1.2e-5 at 100 cells (its check's limit is 1e-2); Newton's tolerance 1e-10
    assert result.checks["balance_A"]["value"] < 1e-4 and result.checks["residual"]["value"] < 1e-10
    assert result.failed_checks == []


@pytest.mark.one_process(reason="COMM_SELF models only")
def test_grid_oscillation_is_counted():
    """A node-to-node swing planted into a smooth state is counted by the
    oscillation check (and makes the state fail it)."""
    from dolfinx_halo.driver.checks import assess

    model = Model(get_geometry("sphere"), Parameters(alpha=0.1, Gamma=2.5, V0=1.0), 40, comm=MPI.COMM_SELF)
    run_strategy(model, "newton", stability=False)
    by_name = {c.name: c for c in assess(model, steady=False)}
    assert by_name["oscillation"].ok and by_name["oscillation"].value == 0
    x = model.Q.tabulate_dof_coordinates()[:, 0]
    swing = (x > 0.3) & (x < 0.7)
    model.A.x.array[swing] *= 1 + 0.5 * np.where(np.round(x[swing] * 40).astype(int) % 2 == 0, 1, -1)
    by_name = {c.name: c for c in assess(model, steady=False)}
    assert not by_name["oscillation"].ok and by_name["oscillation"].value >= 10


@pytest.mark.one_process(reason="COMM_SELF models only")
@pytest.mark.parametrize("Gamma, V0", [(0.1, 1.3), (0.1, 3.0)])
def test_singular_centre_artefact_is_self_similar_and_inside_the_core(Gamma, V0):
    """alpha = 0 with Gamma << 3 V0: A = R^(Gamma/V0 - 3), nearly not integrable.
    The P1 solution over- and undershoots at the first nodes by the same
    factors at 40 and 160 cells (the artefact is the singular centre's, a fixed
    number of cells wide, not a want of resolution), is within 3.5 % of the exact
    A outside the CORE_CELLS core, and the state is certified."""
    from dolfinx_halo.driver.checks import CORE_CELLS
    from dolfinx_halo.evaluation import radial_profile

    ratios = []
    for cells in (40, 160):
        model = Model(get_geometry("sphere"), Parameters(alpha=0.0, Gamma=Gamma, V0=V0), cells, comm=MPI.COMM_SELF)
        result = run_strategy(model, "newton", stability=False)
        assert result.status == "steady", result.message
        # said, not hidden: the core's undershoot is reported (information, not a failure)
        assert result.checks["centre_core"]["ok"] and result.checks["centre_core"]["value"] < -0.01
        columns = model.comm.bcast(radial_profile({"A": model.A}), root=0)
        r, A = columns["r"][1:], columns["A"][1:]
        ratio = A / r ** (Gamma / V0 - 3)
        outside = r >= CORE_CELLS / cells - 1e-12
        assert np.max(np.abs(ratio[outside] - 1)) < 0.035
        assert np.any(ratio[~outside] < 0)  # the artefact is there, in the core
        ratios.append(ratio[:5])
    assert np.allclose(ratios[0], ratios[1], rtol=2e-3)


@pytest.mark.serial
def test_fixed_steps_that_are_not_time_accurate_are_caught(tmp_path):
    """The stress suite's two silent failures (fixed steps 'completed' while the
    peak of A was 19 % off against dT / 4): the same run at 2 dT now judges the
    answer, 'unresolved' with the step that would do; an accurate run passes."""
    strip = ["solve", "--geometry", "strip", "--cells", "40", "--T", "1.60231299044881", "--cfl", "1.7075",
             "--alpha=6.6395", "--Gamma=0.067753", "--V0=0.27973", "--M=5.2472", "--B=0.30889", "--nu=2.2",
             "--e-b=3.4658"]
    proc = run_cli(*strip, "--out", tmp_path / "strip")
    assert proc.returncode == 3, proc.stderr
    s = summary_of(tmp_path / "strip")
    assert s["status"] == "unresolved" and s["failed_checks"] == ["time_error"]
    assert s["checks"]["time_error"]["value"] > 0.05 and "--dt <=" in s["message"]
    proc = run_cli("solve", "--geometry", "sphere", "--cells", "100", "--T", "5", "--out", tmp_path / "halo")
    assert proc.returncode == 0, proc.stderr
    assert summary_of(tmp_path / "halo")["checks"]["time_error"]["value"] < 1e-4  # measured 1.1e-5


def test_a_square_is_refined_where_A_varies_until_its_balances_hold(tmp_out):
    """On a 2D mesh a steady state that fails only resolution checks is refined locally, level by
    level (driver/refinement.py: the cells where A varies by more than GRADE_THETA of itself),
    by default: demo_merge's small square (edge 1/2, 16 cells) misses its balances by 2.3 % on its
    own mesh and holds them after one level (0.47 %). The answer says its mesh (cells asked,
    mesh_levels) and a resume refuses the geometry's own mesh for it."""
    from dolfinx_halo import Case, run
    from dolfinx_halo.driver import refinement
    from dolfinx_halo.io.runfolder import FolderError
    from dolfinx_halo.simulation import resume
    from dolfinx_halo.studies.merge import MERGE_CASE

    quiet = lambda *a, **k: None  # noqa: E731
    case = Case(geometry="square", extent=(0.5, 0.5), cells=16, steady=True, params=MERGE_CASE.params,
                stability=False, diagnose=False)
    unrefined = run(replace(case, refine="off"), comm=MPI.COMM_WORLD, log=quiet)
    own = unrefined.summary
    assert own["status"] == "unresolved" and set(own["failed_checks"]) == {"balance_A", "balance_e"}
    assert own["mesh_levels"] == 0 and own["checks"]["balance_A"]["value"] > 0.02
    coarse = unrefined.model  # a failed balance also refines every cell on the assembling boundary
    plain, balance = (refinement._finer(coarse, coarse, {}, failed) for failed in (set(), {"balance_e"}))
    assert plain.levels == balance.levels == 1 and coarse.h_boundary() == pytest.approx(1 / 16)
    assert balance.h_boundary() <= 1 / 32 + 1e-12 and balance.h_boundary() <= plain.h_boundary()
    assert refinement._nodes(coarse.mesh) < refinement._nodes(plain.mesh) <= refinement._nodes(balance.mesh)
    out = os.path.join(tmp_out, "graded")
    s = run(case, out, comm=MPI.COMM_WORLD, log=quiet).summary
    assert s["status"] == "steady" and all(c["ok"] for c in s["checks"].values())
    assert s["cells"] == 16 and s["mesh_levels"] >= 1 and s["refinements"][0] == {
        "cells": 16, "levels": 0, "failed_checks": own["failed_checks"]}
    assert s["checks"]["balance_A"]["value"] < 0.006 and s["dofs"] > own["dofs"]
    assert f"graded {s['mesh_levels']} level" in s["message"] or "refined from 16 cells:" in s["message"]
    with pytest.raises(FolderError, match="levels"):
        resume(out, comm=MPI.COMM_WORLD, T=1.0, log=quiet)
