"""Adaptive BDF2 of the coupled system (dolfinx_halo.driver.strategies.bdf2): its formulas, its
order and error estimate on the radial halo, and the location of the merge events."""

import json

import numpy as np
import pytest
from mpi4py import MPI

from conftest import run_cli, run_main
from dolfinx_halo.driver.strategies.bdf2 import _formula
from dolfinx_halo.driver import run_strategy
from dolfinx_halo.geometry import get_geometry
from dolfinx_halo.model import Model
from dolfinx_halo.parameters import Parameters

HALO = Parameters(alpha=0.1, Gamma=2.5, V0=1.0, M=0.0, B=0.0, nu=1.0)


@pytest.mark.one_process(reason="numpy only")
def test_constant_step_formula_is_bdf2_with_milne_factor_two_elevenths():
    w = [np.array([1.0]), np.array([2.0]), np.array([4.0])]
    history = [(0.0, w[0]), (0.1, w[1]), (0.2, w[2])]
    shift, target, predictor, factor = _formula(history, 0.3)
    assert np.isclose(shift, 1.5 / 0.1)  # (3 w_{n+1} - 4 w_n + w_{n-1}) / (2 h)
    assert np.allclose(target, (4 * w[2] - w[1]) / 3)
    assert np.allclose(predictor, 3 * w[2] - 3 * w[1] + w[0])  # the quadratic through the three
    assert np.isclose(factor, 2.0 / 11.0)
    shift, target, predictor, factor = _formula(history[:1], 0.05)  # the first step: backward Euler
    assert np.isclose(shift, 20.0) and np.allclose(target, w[0]) and factor == 1.0


@pytest.mark.one_process(reason="numpy only")
def test_variable_step_formula_integrates_a_quadratic_exactly():
    """BDF2 and its predictor are exact for quadratics, at any step ratio."""
    y = lambda t: 1.0 + 2.0 * t - 3.0 * t ** 2  # noqa: E731
    dy = lambda t: 2.0 - 6.0 * t  # noqa: E731
    ts = [0.0, 0.1, 0.25, 0.55]  # step ratios 1.5, 2
    history = [(t, np.array([y(t)])) for t in ts[:3]]
    shift, target, predictor, _ = _formula(history, ts[3])
    # y_{n+1} solves shift (y - target) = f(t_{n+1}) when y is the exact solution
    assert np.isclose(shift * (y(ts[3]) - target[0]), dy(ts[3]))
    assert np.isclose(predictor[0], y(ts[3]))


@pytest.fixture(scope="module")
def halo_runs():
    """The sphere halo from the uniform state to T = 1 at several rtol (one process)."""
    model = Model(get_geometry("sphere"), HALO, 60, comm=MPI.COMM_SELF)
    start = model.snapshot()
    runs = {}
    for rtol in (1e-2, 1e-3, 1e-4, 1e-6):
        model.restore(start)
        result = run_strategy(model, "bdf2", T=1.0, rtol=rtol)
        runs[rtol] = (result, model.A.x.array.copy())
    return model, runs


@pytest.mark.one_process(reason="COMM_SELF models only")
def test_bdf2_is_second_order_and_its_error_estimate_bounds_the_error(halo_runs):
    model, runs = halo_runs
    weights = model.functionals.node_weights()
    reference = runs[1e-6][1]
    errors, steps = {}, {}
    for rtol in (1e-2, 1e-3, 1e-4):
        result, A = runs[rtol]
        assert result.status == "completed", result.message
        assert result.checks["time_error"]["ok"]
        errors[rtol] = np.sum(weights * np.abs(A - reference)) / np.sum(weights * np.abs(reference))
        steps[rtol] = result.steps
        # the summed local estimates bound the error, and not by orders of magnitude (3.9-5.0x measured)
        assert errors[rtol] <= result.checks["time_error"]["value"] < 20 * errors[rtol]
    order = np.log(errors[1e-2] / errors[1e-4]) / np.log(steps[1e-4] / steps[1e-2])
    assert order > 1.7, (errors, steps)  # second order in the number of steps
    assert errors[1e-2] > errors[1e-3] > errors[1e-4]


@pytest.mark.one_process(reason="COMM_SELF models only")
def test_bdf2_and_backward_euler_converge_to_the_same_transient(halo_runs):
    model, runs = halo_runs
    reference = runs[1e-6][1]
    weights = model.functionals.node_weights()
    model.set_initial_state()
    distance = []
    for dt in (0.01, 0.005):
        model.set_initial_state()
        assert run_strategy(model, "transient", T=1.0, dt=dt).status == "completed"
        distance.append(np.sum(weights * np.abs(model.A.x.array - reference)) / np.sum(weights * reference))
    assert 1.7 < distance[0] / distance[1] < 2.3  # backward Euler's first-order error, to BDF2's limit


@pytest.mark.one_process(reason="numpy only")
def test_merge_events_are_located_inside_the_step_where_they_happen():
    """The ridge count and the centre event on a line whose inner ridges fade linearly in
    time, and the relaxation time of a field decaying to its limit: each located on the
    quadratic through the last three states, inside the step, to its tolerance."""
    from dolfinx_halo.studies.merge import observables as obs

    x = np.linspace(0.0, 1.0, 399)
    bumps = lambda c: sum(np.exp(-((x - x0) / 0.06) ** 2) for x0 in (0.5 - c, 0.5 + c))  # noqa: E731
    line = lambda t: bumps(0.3) + (1.0 - t / 1.2) * bumps(0.1)  # noqa: E731 (two halos, four ridges)
    ts = [0.0, 0.4, 0.9, 1.2]
    tm = obs.ridge_merge_time(ts, [line(t) for t in ts])
    assert 0.9 < tm <= 1.2
    assert obs.ridges(line(tm)) <= 2 < obs.ridges(line(tm - 1e-6))
    # the centre value of a ridge decaying like exp(-t) against a constant maximum: exact on a quadratic
    centre = lambda t: np.array([1.0, 0.5 * (1.0 - t / 2.0), 1.0])  # noqa: E731
    ts = [0.0, 0.5, 1.0, 1.5, 1.9]
    te = obs.centre_event(ts, [centre(t) for t in ts], 1, level=0.05)
    assert np.isclose(te, 1.8, atol=1e-8)  # 0.5 (1 - t / 2) = 0.05
    # the relaxation time of a state 1 + 2 exp(-t) toward 1 (linear in A: L1 of a constant field)
    states = [np.full(3, 1.0 + 2.0 * np.exp(-t)) for t in ts]
    tr = obs.relaxation_time(ts, states, np.ones(3), lambda a: float(np.sum(np.abs(a))), level=0.5)
    assert abs(tr - np.log(4.0)) < 0.01  # 2 exp(-t) = 0.5; the quadratic through three states


@pytest.mark.slow
@pytest.mark.serial
def test_solve_with_rtol_runs_bdf2_and_reports_its_time_error(tmp_path):
    proc = run_cli("solve", "--geometry", "sphere", "--cells", "40", "--T", "1", "--rtol", "1e-3",
                   "--alpha", "0.1", "--Gamma", "2.5", "--V0", "1", "--nu", "1", "--out", tmp_path / "r")
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert summary["solver"] == "bdf2" and summary["status"] == "completed"
    assert summary["checks"]["time_error"]["ok"] and summary["checks"]["time_error"]["value"] > 0
    for bad in (["--rtol", "2"], ["--rtol", "1e-3", "--steady"]):
        args = ["solve", "--geometry", "sphere", "--cells", "20", *bad, "--out", tmp_path / "bad"]
        if "--steady" not in bad:
            args += ["--T", "1"]
        status, _, err = run_main(*args)
        assert status == 2 and "rtol" in err, err


@pytest.mark.slow
@pytest.mark.serial
def test_a_resumed_bdf2_run_agrees_with_the_uninterrupted_one_to_its_tolerance(tmp_path):
    """resume restarts BDF2's history (a short backward-Euler step): not bit-identical,
    but within the run's own accuracy."""
    import csv

    common = ["--geometry", "sphere", "--cells", "60", "--rtol", "1e-4", "-q"]
    assert run_cli("solve", *common, "--T", "1", "--checkpoint-interval", "0.25",
                   "--out", tmp_path / "a").returncode == 0
    proc = run_cli("resume", tmp_path / "a", "--T", "2", "-q")
    assert proc.returncode == 0, proc.stderr
    assert run_cli("solve", *common, "--T", "2", "--out", tmp_path / "b").returncode == 0
    rows = [list(csv.DictReader(open(tmp_path / f / "profile.csv"))) for f in ("a", "b")]
    A = [np.array([float(r["A"]) for r in part]) for part in rows]
    assert json.loads((tmp_path / "a" / "summary.json").read_text())["solver"] == "bdf2"
    assert np.max(np.abs(A[0] - A[1])) < 1e-3 * np.max(A[1])
