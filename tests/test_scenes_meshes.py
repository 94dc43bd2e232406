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
    xdg = {"XDG_CACHE_HOME": str(tmp_path / "xdg")}
    proc = run_cli("demo_merge", "--quick", "--out", tmp_path / "merge", ranks=2, cwd=tmp_path, env=xdg)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "merge" / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["geometry"] == "quarter_square"
    # the relaxation time over three resolutions: converged in h, its bar space + time, at most 1 %
    runs = {r["name"]: r for r in summary["merge_time_runs"]}
    assert [runs[f"relax_{n}"]["cells"] for n in (16, 32, 64)] == [16, 32, 64]
    assert all(r["status"] == "completed" for r in runs.values())
    assert summary["merge_time_order"] > 1
    t, bar = summary["merge_time"], summary["merge_time_error"]
    assert 0.9 < t < 1.0 and np.isclose(bar, summary["merge_time_error_space"] + summary["merge_time_error_time"])
    assert 0 < bar < 0.01 * t
    assert abs(runs["relax_64"]["value"] - t) <= bar  # the finest run lies within the bar
    # the paper's plain ridge count on these uniform meshes moves with h (reported, not an answer)
    counts = summary["ridge_count_merge_times"]
    assert counts["relax_16"] < counts["relax_32"] < counts["relax_64"]
    assert "the halos merged (A within 5 % of the merged halo) at T = " in proc.stdout and "+-" in proc.stdout
    assert summary["steady_state"]["status"] == "steady" and summary["steady_state"]["residual"] < 1e-10
    # frames of the whole square (the quarter unfolded), the merged steady state in steady/
    assert len(summary["frames"]) >= 6 and (tmp_path / "merge" / "steady" / "A_steady.png").exists()
    assert (tmp_path / "merge" / "fields.xdmf").exists()
    # the small-square states are cached in the user cache, keyed by their cases: a second run reuses
    # them, and DOLFINX_HALO_CACHE=off computes them again and stores nothing
    cached = sorted((tmp_path / "xdg" / "dolfinx_halo").glob("small_square_*.h5"))
    assert len(cached) == 3 and not (tmp_path / "results").exists()
    proc = run_cli("demo_merge", "--quick", "--out", tmp_path / "again", cwd=tmp_path, env=xdg)
    assert proc.returncode == 0 and "computing" not in proc.stdout, proc.stderr
    again = json.loads((tmp_path / "again" / "summary.json").read_text())
    assert abs(again["merge_time"] - t) < 1e-6  # 1 rank against 2: the same answer
    off = run_cli("demo_merge", "--quick", "--out", tmp_path / "off", cwd=tmp_path, ranks=2,
                  env={"DOLFINX_HALO_CACHE": "off"})
    assert off.returncode == 0 and "computing the steady halo" in off.stdout, off.stderr
    assert sorted((tmp_path / "xdg" / "dolfinx_halo").glob("small_square_*.h5")) == cached


def test_the_quarter_square_gives_the_whole_square_s_merge(tmp_path):
    """Mirror symmetry: the relaxation time on the quarter equals the whole square's (16 cells)."""
    from dataclasses import replace

    from dolfinx_halo.studies.merge import MERGE_CASE
    from dolfinx_halo.studies.merge.run import merge_run

    times = {}
    for geometry in ("quarter_square", "square"):
        case = replace(MERGE_CASE, geometry=geometry, cells=16, T=4.0, output_interval=4.0)
        m = merge_run(case, str(tmp_path / geometry), log=lambda *a: None)
        assert m.status == "completed" and m.steady_status == "steady"
        times[geometry] = m.relaxation_time
    assert abs(times["quarter_square"] - times["square"]) < 1e-4 * times["square"], times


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
    assert "the halos merged (" in proc.stdout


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
