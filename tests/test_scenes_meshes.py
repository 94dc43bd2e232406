"""The 2D and 3D mesh scenes end to end at coarse resolution."""

import json

import numpy as np
import pytest

from conftest import run_cli
from dolfinx_halo.io.files import read_csv

pytestmark = pytest.mark.serial


def test_demo_square_has_a_closed_ridge(tmp_path):
    out = tmp_path / "square"
    proc = run_cli("demo_square", "--quick", "--out", out)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["steady"] and summary["geometry"] == "square"
    # the maximum of A is neither at the centre nor on the boundary ...
    assert 0.05 < summary["peak_r"] < 0.45 and summary["peak_A"] > 1.5
    assert summary["center_A"] < 0.5
    # ... and the profile along the ray from the centre rises to a ridge and falls to the edge
    profile = read_csv(out / "profile.csv")
    i = int(np.argmax(profile["A"]))
    assert 0 < i < len(profile["r"]) - 1 and profile["A"][i] > 1.5 * profile["A"][-1]
    assert summary["solver"] == "newton" and summary["residual"] < 1e-10
    assert (out / "A_T0000.000.png").exists() and (out / "A_steady.png").exists()  # start and answer


def test_demo_merge_quick_under_mpirun(tmp_path):
    proc = run_cli("demo_merge", "--quick", "--out", tmp_path / "merge", ranks=2, cwd=tmp_path)
    summary = json.loads((tmp_path / "merge" / "summary.json").read_text())
    # at --quick (16 cells) the merged steady state is found but fails the oscillation check:
    # reported as such, exit status 3; the merge time is the time loop's and stands
    assert summary["status"] in ("steady", "unresolved"), proc.stderr
    assert proc.returncode == (0 if summary["steady"] else 3), proc.stderr
    assert summary["steady"] or summary["steady_state"]["failed_checks"] or summary["merge_status"] != "completed"
    assert summary["ranks"] == 2
    ridges = [n for _, n in summary["ridges_history"]]
    assert ridges[0] == 4 and ridges[-1] == 2  # two halos, then one
    assert 0.5 < summary["merge_time"] < summary["t_end"]
    # adaptive BDF2: the merge time with its error bar, from the same merge at 8 x rtol
    assert summary["solver"] == "bdf2" and summary["merge_time_rtol"] > 0
    error = summary["merge_time_error"]
    assert 0 < error < 0.01 * summary["merge_time"]
    assert np.isclose(error, abs(summary["merge_time"] - summary["merge_time_companion"]))
    assert "the halos merged at T = " in proc.stdout and "+-" in proc.stdout
    # the time loop stops once merged; Newton gives the steady state from there
    assert 0.5 <= summary["t_end"] - summary["merge_time"] < 0.8
    assert summary["steady_state"]["solver"] == "newton" and summary["steady_state"]["residual"] < 1e-10
    assert len(summary["frames"]) >= 5
    assert (tmp_path / "merge" / "fields.xdmf").exists()
    # the small-square state is cached, keyed by its parameters: a second run reuses it
    assert len(list((tmp_path / "results" / "cache").glob("small_square_*.h5"))) == 1
    proc = run_cli("demo_merge", "--quick", "--out", tmp_path / "again", cwd=tmp_path)
    assert proc.returncode in (0, 3) and "from results/cache" in proc.stdout, proc.stderr
    again = json.loads((tmp_path / "again" / "summary.json").read_text())
    # 1 rank against 2: the adaptive steps differ with rounding, within the error bar
    assert abs(again["merge_time"] - summary["merge_time"]) < error


def test_demo_merge_from_a_cold_jit_cache_on_two_ranks(tmp_path):
    """A new user's first run: an empty FFCx cache and no small square cached. dolfinx
    0.5's FFCx changed the mesh's coordinate element at the first compile on it, so the
    BDF2 stepper's TestFunctions (made after) differed from the steady residual's (made
    before): UFL's 'Found different Arguments' on 2 ranks, 3 times out of 3 (see
    dolfinx_halo.compat.settle_coordinate_element)."""
    proc = run_cli("demo_merge", "--quick", "--out", tmp_path / "merge", ranks=2, cwd=tmp_path,
                   env={"XDG_CACHE_HOME": str(tmp_path / "jit")})
    assert "Found different Arguments" not in proc.stderr + proc.stdout
    assert proc.returncode in (0, 3), proc.stderr[-3000:]
    assert any((tmp_path / "jit" / "fenics").iterdir())  # it did compile into its own cache
    assert "the halos merged at T = " in proc.stdout


def test_demo_ball_agrees_with_the_sphere_reduction(tmp_path):
    out = tmp_path / "ball"
    proc = run_cli("demo_ball", "--quick", "--out", out)
    assert proc.returncode in (0, 3), proc.stderr  # 3: the quick ball is unresolved (said so below)
    comparison = json.loads((out / "comparison.json").read_text())
    # the quick ball (5 cells) is found but unresolved (grid extrema, strain balance): said so, and still close
    assert comparison["sphere"]["steady"] and comparison["ball"]["found"]
    assert comparison["ball"]["steady"] or comparison["ball"]["failed_checks"]
    assert abs(comparison["peak_r_difference"]) < 0.05  # a halo at the same radius ...
    assert abs(comparison["peak_A_relative_difference"]) < 0.12  # ... of nearly the same height
    assert (out / "profile.png").exists()
