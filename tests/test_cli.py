"""The command line end to end: the files and fields other tools rely on."""

import json
import os

import numpy as np
import pytest

from conftest import run_cli, run_main
from dolfinx_halo.io.files import read_csv
from dolfinx_halo.io.xdmf import read_index

pytestmark = pytest.mark.serial

SUMMARY_KEYS = {"params", "geometry", "cells", "dofs", "ranks", "wall_s", "steps", "t_end", "steady",
                "residual", "peak_r", "peak_A", "centre_A", "min_A", "max_e", "mass", "dolfinx_version"}
PROFILE_COLUMNS = ["r", "A", "e", "V", "sigma_viscous", "sigma_elastic", "sigma_myosin", "sigma_total", "core"]


def test_solve_steady_sphere_writes_the_contract(tmp_path):
    out = tmp_path / "halo"
    proc = run_cli("solve", "--geometry", "sphere", "--alpha", "0.1", "--Gamma", "2.5", "--V0", "1",
                   "--M", "0", "--B", "0", "--nu", "1", "--cells", "100", "--steady", "--out", out)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert SUMMARY_KEYS <= summary.keys()
    assert summary["params"]["Gamma"] == 2.5 and summary["geometry"] == "sphere"
    assert summary["steady"] is True
    assert summary["cells"] == 100 and summary["ranks"] == 1 and summary["steps"] > 10
    assert 0.4 < summary["peak_r"] < 0.65 and summary["peak_A"] > 1.3  # a halo, not a centre peak
    assert abs(summary["mass"] / (4 / 3 * np.pi) - 1.2) < 1e-4  # mean A = 3 V0 / Gamma (1.4e-5 off at 100 cells)
    assert summary["max_e"] > 100  # the singular centre strain of the halo regime

    profile = read_csv(out / "profile.csv")
    assert list(profile) == PROFILE_COLUMNS
    r = profile["r"]
    # the default steady radial mesh is graded toward the centre and ends at R_MIN = 1e-4
    assert np.all(np.diff(r) > 0) and np.isclose(r[0], 1e-4) and r[-1] == 1
    assert np.isclose(profile["V"][-1], -1.0) and abs(profile["V"][0]) < 1e-3
    # a halo: A -> 0 at the centre (its exponent positive, as predicted), no singular core
    centre = summary["centre"]
    # the fitted exponent 1.2857063 against the predicted Gamma / kappa - 3 = 1.2855881 (1.2e-4)
    assert centre["A_exponent"] > 0 and abs(centre["A_exponent"] - centre["A_exponent_predicted"]) < 1e-3
    assert summary["singular_centre"] is None and not np.any(profile["core"])
    assert np.isclose(profile["A"][-1], 1.0) and np.isclose(profile["e"][-1], 1.0)
    i = np.argmax(profile["A"])
    assert np.isclose(r[i], summary["peak_r"]) and np.isclose(profile["A"][i], summary["peak_A"])
    # the force balance keeps the total stress constant away from the singular centre
    inner = r > 0.1
    total = profile["sigma_total"][inner]
    assert np.ptp(total) < 1e-3 * np.max(np.abs(profile["sigma_viscous"][inner]))  # measured 1.4e-4

    assert summary["solver"] == "newton" and summary["residual"] < 1e-10  # relative steady residual
    assert summary["stability"]["computed"] and summary["stability"]["stable"]
    frames = read_index(out / "fields.xdmf")["frames"]
    assert len(frames) == 1 and set(frames[0][1]) == {"A", "e", "V"}  # Newton writes its answer, not a search
    assert (out / "fields.xdmf").exists()


def test_steady_mode_says_when_it_did_not_get_there(tmp_path):
    proc = run_cli("solve", "--geometry", "strip", "--cells", "40", "--steady", "--solver", "pseudo-time",
                   "--T-max", "0.5", "--no-diagnose", "--out", tmp_path / "short")
    assert proc.returncode == 3, proc.stderr
    assert "NOT STEADY" in proc.stdout
    summary = json.loads((tmp_path / "short" / "summary.json").read_text())
    assert summary["steady"] is False and summary["status"] == "not_steady" and np.isclose(summary["t_end"], 0.5)
    assert len(read_index(tmp_path / "short" / "fields.xdmf")["frames"]) == 1  # a steady search writes its answer only...
    proc = run_cli("solve", "--geometry", "strip", "--cells", "40", "--steady", "--solver", "pseudo-time",
                   "--T-max", "0.5", "--output-interval", "0.1", "--no-diagnose", "--out", tmp_path / "frames")
    assert len(read_index(tmp_path / "frames" / "fields.xdmf")["frames"]) >= 5  # ...unless frames of the search are asked for


def test_newton_that_fails_says_so_with_status_3(tmp_path):
    """Where Newton finds no steady state (myosin M = 10: a fold; the pseudo-time
    fallback cut to 10 steps, no probe) the run ends 'not_steady', exit 3, never 'steady'."""
    proc = run_cli("solve", "--geometry", "sphere", "--cells", "40", "--steady", "--M", "10", "--alpha", "0.1",
                   "--Gamma", "2.5", "--V0", "1", "--nu", "1", "--max-steps", "10", "--no-diagnose",
                   "--out", tmp_path / "n")
    assert proc.returncode == 3, proc.stderr
    summary = json.loads((tmp_path / "n" / "summary.json").read_text())
    assert summary["status"] == "not_steady" and summary["steady"] is False
    assert "NOT STEADY (newton)" in proc.stdout


def test_a_tolerance_below_rounding_is_met_at_the_rounding_floor(tmp_path):
    """--newton-tol 1e-300 cannot be reached: the state is certified by a Newton
    correction at rounding instead, and the message says so (solvers/newton.py)."""
    proc = run_cli("solve", "--geometry", "sphere", "--cells", "40", "--steady", "--newton-tol", "1e-300",
                   "--out", tmp_path / "n")
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "n" / "summary.json").read_text())
    assert summary["status"] == "steady" and 0 < summary["residual"] < 1e-12
    assert "converged to rounding" in summary["message"]
    assert summary["checks"]["residual"]["ok"] and summary["checks"]["residual"]["limit"] == summary["residual"]


@pytest.mark.parametrize("args", [
    ["solve", "--geometry", "torus", "--cells", "10", "--T", "1", "--out", "x"],
    ["solve", "--geometry", "sphere", "--cells", "0", "--T", "1", "--out", "x"],
    ["solve", "--geometry", "sphere", "--cells", "10", "--V0", "-1", "--T", "1", "--out", "x"],
    ["solve", "--geometry", "sphere", "--cells", "10", "--out", "x"],
    ["solve", "--geometry", "sphere", "--cells", "10", "--T", "1", "--steady", "--out", "x"],
    ["solve", "--geometry", "sphere", "--cells", "10", "--steady", "--solver", "foo", "--out", "x"],
    ["solve", "--geometry", "sphere", "--cells", "10", "--steady", "--newton-tol", "nan", "--out", "x"],
    ["solve", "--geometry", "sphere", "--cells", "10", "--steady", "--newton-tol", "inf", "--out", "x"],
    ["solve", "--geometry", "sphere", "--cells", "10", "--steady", "--newton-tol", "1", "--out", "x"],
    ["solve", "--geometry", "sphere", "--cells", "10", "--T", "inf", "--out", "x"],
    ["frobnicate"],
    [],
])
def test_bad_arguments_give_one_line_and_status_2(args, tmp_path):
    status, _, err = run_main(*args, cwd=tmp_path)
    assert status == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "error" in lines[0], err
    assert not os.path.exists(tmp_path / "x")


def test_help_and_list():
    proc = run_cli("solve", "--help")
    assert proc.returncode == 0
    for option in ("--geometry", "--alpha", "--Gamma", "--V0", "--M", "--B", "--nu", "--cells",
                   "--degree", "--dt", "--T", "--steady", "--out", "--e-b", "--relaxation"):
        assert option in proc.stdout
    proc = run_cli("list")
    assert proc.returncode == 0 and "demo_halo" in proc.stdout


@pytest.mark.slow
def test_demo_halo_quick_writes_profile_png(tmp_path):
    proc = run_cli("demo_halo", "--quick", "--out", tmp_path / "demo")
    assert proc.returncode == 0, proc.stderr
    png = tmp_path / "demo" / "profile.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    summary = json.loads((tmp_path / "demo" / "summary.json").read_text())
    assert summary["steady"] and 0.4 < summary["peak_r"] < 0.65
    # a scene on another geometry (demo_merge --geometry square: the whole square)
    proc = run_cli("demo_halo", "--quick", "--geometry", "cylinder", "--out", tmp_path / "cyl")
    assert proc.returncode == 0, proc.stderr
    assert json.loads((tmp_path / "cyl" / "summary.json").read_text())["geometry"] == "cylinder"


def test_the_parser_imports_no_scene_it_does_not_run():
    import subprocess
    import sys

    code = ("import sys; from dolfinx_halo import cli; cli.build_parser(['solve', '--help']); "
            "print(sorted(m for m in sys.modules if '.demos.demo_' in m))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
    code = ("import sys; from dolfinx_halo import cli; cli.build_parser(['demo_halo']); "
            "print(sorted(m for m in sys.modules if '.demos.demo_' in m))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "['dolfinx_halo.demos.demo_halo']"


def test_ctrl_c_ends_a_run_with_one_line_and_status_130(tmp_path):
    """SIGINT (Ctrl-C) in the middle of a run: one line naming the signal and
    the incomplete folder, exit status 128 + 2, no traceback."""
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "stopped"
    proc = subprocess.Popen([sys.executable, "-m", "dolfinx_halo", "solve", "--geometry", "square", "--cells", "64",
                             "--steady", "--solver", "pseudo-time", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while not (out / "fields.h5").exists() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.2)
    time.sleep(1.0)
    assert proc.poll() is None, "the run ended before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    lines = [line for line in err.strip().splitlines() if not line.startswith("INFO")]
    assert proc.returncode == 130, err
    assert len(lines) == 1 and "stopped by SIGINT" in lines[0] and str(out) in lines[0], err
