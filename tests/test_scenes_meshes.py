"""The 2D and 3D mesh scenes end to end at coarse resolution."""

import json

import numpy as np
import pytest

from conftest import run_cli
from dolfinx_halo.io.files import read_csv

pytestmark = [pytest.mark.serial, pytest.mark.slow]


def test_demo_square_has_a_closed_ridge(tmp_path):
    out = tmp_path / "square"
    proc = run_cli("demo_square", "--quick", "--out", out)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["steady"] and summary["geometry"] == "square"
    # the maximum of A is neither at the centre nor on the boundary ...
    assert 0.05 < summary["peak_r"] < 0.45 and summary["peak_A"] > 1.5
    assert summary["centre_A"] < 0.5
    # ... and the profile along the ray from the centre rises to a ridge and falls to the edge
    profile = read_csv(out / "profile.csv")
    i = int(np.argmax(profile["A"]))
    assert 0 < i < len(profile["r"]) - 1 and profile["A"][i] > 1.5 * profile["A"][-1]
    assert summary["solver"] == "newton" and summary["residual"] < 1e-10
    assert (out / "A_T0000.000.png").exists() and (out / "A_steady.png").exists()  # start and answer


def test_demo_merge_quick_under_mpirun_from_cold_caches(tmp_path):
    """A new user's first run, on 2 ranks: an empty FFCx cache and no small square cached (they
    are read as shipped with the package).
    dolfinx 0.5's FFCx changed the mesh's coordinate element at the first compile on it,
    so the BDF2 stepper's TestFunctions (made after) differed from the steady residual's
    (made before): UFL's 'Found different Arguments' on 2 ranks, 3 times out of 3 (see
    dolfinx_halo.compat.settle_coordinate_element). Then the same scene on 1 rank from
    the cache: the same answer."""
    xdg = {"XDG_CACHE_HOME": str(tmp_path / "xdg")}  # FFCx's cache and the scene's, both empty
    proc = run_cli("demo_merge", "--quick", "--out", tmp_path / "merge", ranks=2, cwd=tmp_path, env=xdg)
    assert "Found different Arguments" not in proc.stderr + proc.stdout
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert any((tmp_path / "xdg" / "fenics").iterdir())  # it did compile into its own cache
    assert "as shipped with the package" in proc.stdout and "computing" not in proc.stdout
    summary = json.loads((tmp_path / "merge" / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["geometry"] == "quarter_square"
    # the relaxation time over three resolutions: converged in h, its bar space + time, at most 1 %
    runs = {r["name"]: r for r in summary["merge_time_runs"]}
    assert [runs[f"relax_{n}"]["cells"] for n in (16, 32, 64)] == [16, 32, 64]
    assert all(r["status"] == "completed" for r in runs.values())
    assert 1.7 < summary["merge_time_order"] < 2.0  # measured 1.86 (1.71-1.86 over the scene's families)
    t, bar = summary["merge_time"], summary["merge_time_error"]
    assert np.isclose(bar, summary["merge_time_error_space"] + summary["merge_time_error_time"])
    assert 0 < bar < 0.01 * t
    # against the finer family's answer (the default scene, 32 / 64 / 128 cells: 0.95341 +- 0.0027,
    # README "The merge time"): the two agree within their bars (quick: 0.95367 +- 0.0060)
    assert abs(t - 0.95341) <= max(bar, 0.0027), (t, bar)  # the two bars' larger (measured 0.00026 apart)
    assert abs(t - 0.95367) < 5e-5 and abs(bar - 0.0060) < 5e-4, (t, bar)  # this family's: 0.95367 +- 0.0060
    assert abs(runs["relax_64"]["value"] - t) <= bar  # the finest run lies within the bar
    # the centre event on the quick levels has no limit (5.910, 5.983, 5.948): said so, no run failed
    assert summary["ridge_merge_status"] == "no_limit" and summary["ridge_merge_failed_runs"] == []
    # the paper's plain ridge count on these uniform meshes moves with h (reported, not an answer)
    counts = summary["ridge_count_merge_times"]
    assert counts["relax_16"] < counts["relax_32"] < counts["relax_64"]
    last = proc.stdout.strip().splitlines()[-1]
    assert "the halos merged (A within 5 % of the merged halo) at T = " in last and "+-" in last
    assert "their middle ridge's time has no limit over the levels" in last
    assert summary["steady_state"]["status"] == "steady" and summary["steady_state"]["residual"] < 1e-10
    # frames of the whole square (the quarter unfolded), the merged steady state in steady/
    assert len(summary["frames"]) >= 6 and (tmp_path / "merge" / "steady" / "A_steady.png").exists()
    assert (tmp_path / "merge" / "fields.xdmf").exists()
    # the shipped small squares are read in place (nothing copied into the user cache): a second run reads them too
    assert not (tmp_path / "xdg" / "dolfinx_halo").exists() and not (tmp_path / "results").exists()
    proc = run_cli("demo_merge", "--quick", "--out", tmp_path / "again", cwd=tmp_path, env=xdg)
    assert proc.returncode == 0 and "computing" not in proc.stdout, proc.stderr
    again = json.loads((tmp_path / "again" / "summary.json").read_text())
    assert abs(again["merge_time"] - t) < 1e-6  # 1 rank against 2: the same answer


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


def ball_against_sphere(tmp_path, *options):
    out = tmp_path / "ball"
    proc = run_cli("demo_ball", *options, "--out", out)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert proc.stdout.strip().splitlines()[-1].startswith("demo_ball: steady state (pseudo-time)")
    comparison = json.loads((out / "comparison.json").read_text())
    assert comparison["sphere"]["steady"] and comparison["ball"]["steady"] and not comparison["ball"]["failed_checks"]
    assert comparison["ball"]["peak_definition"] == "shell mean"
    assert (out / "profile.png").exists()
    return comparison


def test_demo_ball_quick_is_certified_near_the_sphere_reduction(tmp_path):
    # 8 cells: every check passes (strain balance 0.84 %); the shell mean's peak measured 0.76 % low in A and
    # 0.3 % out in R against the sphere's; the largest node value 3 % above it (not the peak: it does not converge)
    comparison = ball_against_sphere(tmp_path, "--quick")
    assert abs(comparison["peak_A_relative_difference"]) < 0.015
    assert abs(comparison["peak_r_difference"]) < 0.015 * comparison["sphere"]["peak_r"]
    assert comparison["ball"]["peak_node"]["A"] > comparison["ball"]["peak_A"]


def test_demo_ball_default_is_within_one_percent_of_the_sphere_reduction(tmp_path):
    # the default (12 cells): measured 0.30 % in A, 0.12 % in R, 29 s on 2 ranks
    comparison = ball_against_sphere(tmp_path)
    assert abs(comparison["peak_A_relative_difference"]) < 0.01
    assert abs(comparison["peak_r_difference"]) < 0.01 * comparison["sphere"]["peak_r"]
