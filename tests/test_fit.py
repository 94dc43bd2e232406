"""Fitting the model to radial profiles: the sensitivities, the statistics, the
fit on synthetic data made on another mesh, its verdicts and its command line."""

import json
import math
import re
from dataclasses import replace

import numpy as np
import pytest
from mpi4py import MPI

from conftest import run_cli, run_main
from dolfinx_halo import Case, Parameters, run
from dolfinx_halo.io import progress
from dolfinx_halo.model import Model
from dolfinx_halo.model.sensitivity import sensitivities
from dolfinx_halo.studies.fit import bootstrap, droplets, fit, synthetic_profile, write_profile
from dolfinx_halo.studies.fit.problem import interpolation_matrix
from dolfinx_halo.studies.fit.statistics import gauss_newton, verdict

TRUTH = Parameters(alpha=0.15, Gamma=3.1, V0=0.8)


def _steady(case, model, starts=None):
    with progress.silenced():
        result = run(case, comm=MPI.COMM_SELF, log=lambda *a, **k: None, model=model, starts=starts)
    assert result.steady
    return model.A.x.array.copy()


@pytest.mark.one_process(reason="a COMM_SELF model on each rank")
def test_sensitivities_are_the_derivatives_of_the_steady_state():
    p = replace(TRUTH, B=0.1, M=0.5)
    case = Case(geometry="sphere", cells=100, steady=True, params=p, stability=False, refine="off", diagnose=False)
    model = Model(case.geometry_object(), p, 100, comm=MPI.COMM_SELF)
    A0 = _steady(case, model)
    starts = [(p, model.snapshot())]
    names = ["alpha", "Gamma", "V0", "M", "B"]
    dA = sensitivities(model, names)
    assert np.array_equal(model.A.x.array, A0) and model.params == p  # left as it was
    for name in names:
        h = 1e-4 * getattr(p, name)
        plus = _steady(replace(case, params=replace(p, **{name: getattr(p, name) + h})), model, starts)
        minus = _steady(replace(case, params=replace(p, **{name: getattr(p, name) - h})), model, starts)
        difference = (plus - minus) / (2 * h)
        # measured: 1e-8 to 5e-8 (the steady solves' tolerance over the step)
        assert np.max(np.abs(difference - dA[name]["A"])) <= 1e-6 * np.max(np.abs(dA[name]["A"])), name


def test_the_interpolation_matrix_is_exact_on_linear_functions():
    nodes = np.array([0.0, 0.7, 0.2, 1.0, 0.45])  # any order, as dofs are
    points = np.array([0.0, 0.1, 0.2, 0.33, 0.99, 1.0])
    P = interpolation_matrix(nodes, points)
    assert np.allclose(P @ (2 * nodes + 1), 2 * points + 1) and np.allclose(P.sum(axis=1), 1.0)


def test_gauss_newton_statistics_of_a_linear_model():
    rng = np.random.default_rng(3)
    x = np.linspace(0, 1, 40)
    J = np.column_stack([np.ones_like(x), x])
    r = 0.1 * rng.standard_normal(40)
    stats = gauss_newton(J, r, ["a", "b"])
    s2 = r @ r / 38
    assert np.allclose(stats["covariance"], s2 * np.linalg.inv(J.T @ J))
    assert np.isclose(stats["sigma"] ** 2, s2) and stats["dof"] == 38
    # two columns that are one: their difference is not determined, their sum is
    same = gauss_newton(np.column_stack([x, x, np.ones_like(x)]), r, ["p", "q", "scale"], parameters=2)
    worst = same["combinations"][0]
    assert worst["standard_error"] == np.inf and set(worst["exponents"]) == {"p", "q"}
    assert verdict(worst["standard_error"]) == "not determined" and verdict(0.05) == "determined"
    assert verdict(0.3) == "poorly determined"


@pytest.mark.one_process(reason="every rank fits alone")
def test_a_noise_free_profile_gives_back_its_parameters_from_a_coarser_mesh():
    data = synthetic_profile(TRUTH, points=40, noise=0.0, scale=250.0, cells=400)
    result = fit([data], "sphere", ["Gamma", "V0", "alpha"], cells=100, profile_intervals=False)
    for name, value in result.estimates.items():
        assert abs(value / getattr(TRUTH, name) - 1) < 1e-4, (name, value)  # measured: 1.7e-5 at 100 cells
    assert abs(result.scales[0] / 250.0 - 1) < 1e-4
    assert all(r["same_minimum"] for r in result.runs)  # the three starts end at one minimum


@pytest.mark.one_process(reason="every rank fits alone")
def test_droplets_of_three_radii_share_v0_over_lambda():
    data = droplets(TRUTH, [10.0, 15.0, 20.0], points=30, noise=0.0, scale=100.0, cells=400)
    result = fit(data, "sphere", ["Gamma", "V0", "alpha"], cells=100, starts=1, profile_intervals=False)
    assert [round(p.V0, 6) for p in result.params] == [round(result.estimates["V0"] * 10 / r, 6) for r in (10, 15, 20)]
    for name, value in result.estimates.items():
        assert abs(value / getattr(TRUTH, name) - 1) < 2e-3, (name, value)


@pytest.mark.one_process(reason="every rank fits alone")
def test_alpha_at_a_thousandth_is_said_not_to_be_determined():
    data = synthetic_profile(replace(TRUTH, alpha=0.001), points=60, noise=0.03, scale=250.0, seed=1, cells=400)
    result = fit([data], "sphere", ["Gamma", "V0", "alpha"], cells=100)
    assert "alpha = " in result.words and result.spreads["alpha"] > 0.5
    said = re.search(r"alpha = [^;]*?: (not determined|poorly determined|determined)", result.words)
    assert said and said.group(1) == "not determined", result.words
    # what the data do determine: Gamma / V0 (the alpha = 0 profile depends on it alone)
    best = result.stats["combinations"][-1]
    assert best["standard_error"] < 0.05 and best["exponents"]["Gamma"] * best["exponents"]["V0"] < 0


@pytest.mark.one_process(reason="every rank fits alone")
def test_the_bootstrap_spread_matches_the_standard_errors():
    data = synthetic_profile(TRUTH, points=60, noise=0.03, scale=250.0, seed=1, cells=400)
    result = fit([data], "sphere", ["Gamma", "V0", "alpha"], cells=100, starts=1, profile_intervals=False)
    spread = bootstrap(result, refits=40, seed=2)
    assert spread["refits"] == 40  # measured: no refit fails
    for name, ratio in spread["ratio"].items():  # the robust spread (MAD): measured 0.93-1.02 here; seeds 3, 4:
        assert 0.7 < ratio < 1.4, (name, ratio)   # 0.74-1.07 (a MAD of 40 refits is ~18 % uncertain)
    for name in ("Gamma", "V0"):  # ... and the plain std above it: refits that wander along Gamma / V0
        assert spread["relative_std"][name] >= spread["relative_spread"][name]


@pytest.mark.serial
def test_fit_under_mpirun_writes_a_case_that_solve_reruns(tmp_path):
    data = synthetic_profile(TRUTH, points=40, noise=0.01, scale=250.0, seed=4, cells=400, radius_um=12.0)
    write_profile(tmp_path / "droplet.csv", data)
    out = tmp_path / "fit"
    proc = run_cli("fit", "--profile", tmp_path / "droplet.csv", "--radius", "12", "--fit", "Gamma,V0,alpha",
                   "--fix", "M=0,B=0", "--cells", "100", "--bootstrap", "5", "--out", out,
                   ranks=2)  # the starts and refits dealt to the ranks, rank 0 writes
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "fit.json").read_text())
    assert summary["bootstrap"]["refits"] == 5 and summary["bootstrap"]["failed"] == 0  # every refit converges
    assert "bootstrap (" in proc.stdout and proc.stdout.count("Files in") == 1
    assert set(summary["estimates"]) == {"Gamma", "V0", "alpha"}
    assert np.isclose(summary["v0_over_lambda_um"], 12 * summary["estimates"]["V0"])
    assert len(summary["starts"]) == 3 and summary["verdicts"]["Gamma"] in ("determined", "poorly determined")
    assert np.array(summary["correlation"]).shape == (4, 4) and len(summary["singular_values"]) == 3
    assert (out / "fit.png").stat().st_size > 10_000 and (out / "fitted.csv").exists()
    again = tmp_path / "again"
    proc = run_cli("solve", "--config", out / "case.json", "--out", again)
    assert proc.returncode == 0, proc.stderr
    rerun = json.loads((again / "summary.json").read_text())
    assert math.isclose(rerun["params"]["Gamma"], summary["estimates"]["Gamma"], rel_tol=1e-12)


def _profile(path, rows, header="r,intensity"):
    path.write_text(header + "\n" + "\n".join(",".join(str(v) for v in row) for row in rows) + "\n")
    return path


@pytest.mark.one_process(reason="in-process command line")
@pytest.mark.parametrize("rows, args, words", [
    ([(0.1, 1.0), (0.5, 2.0), (1.0, 3.0)], [], "3 weighted points cannot fit 4 unknowns"),
    ([(0.1 * k, 1.0) for k in range(9)] + [(1.5, 1.0)], [], "r = 1.5 droplet radii is outside [0, 1]"),
    ([(0.1 * k, 1.0) for k in range(9)] + [(0.95, "nan")], [], "intensity has a value that is not a number"),
    ([(0.1 * k, 1.0) for k in range(10)], ["--fit", "Gamma,kappa"], "cannot fit kappa"),
    ([(0.1 * k, 1.0) for k in range(10)], ["--fit", "Gamma", "--fix", "Gamma=2"], "both fitted and fixed"),
    ([(0.1 * k, 1.0) for k in range(10)], ["--radius", "10", "--radius", "20"], "one --radius per --profile"),
    ([(0.1 * k, 1.0) for k in range(10)], ["--start", "alpha=1e-9"], "outside the fit's range"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, rows, args, words):
    path = _profile(tmp_path / "p.csv", rows)
    status, out, err = run_main("fit", "--profile", str(path), *args, "--out", str(tmp_path / "f"))
    assert status == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], err
    assert not (tmp_path / "f").exists()
