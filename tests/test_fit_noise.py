"""The fit's noise models (issue 41, item 2): additive, proportional and Poisson noise, the
weights from the model's means (iteratively reweighted), never from the noisy data; fit.json's
`noise` and `interval_95` (the 95 % profile-likelihood interval)."""

import json

import numpy as np
import pytest

from dolfinx_halo import Parameters
from dolfinx_halo import fit as api_fit
from dolfinx_halo.studies.fit import fit, synthetic_profile
from dolfinx_halo.studies.fit.noise import FLOOR, model_weights, variance

pytestmark = pytest.mark.one_process(reason="every rank fits alone")

TRUTH = Parameters(alpha=0.15, Gamma=3.1, V0=0.8, M=0.0, B=0.0)


def test_the_variance_functions_and_their_floor():
    mu = np.array([0.0, 1.0, 10.0])
    assert np.array_equal(variance("additive", mu), np.ones(3))
    assert np.allclose(variance("proportional", mu), [FLOOR * 100.0, 1.0, 100.0])
    assert np.allclose(variance("poisson", mu, offset=5.0), [5.0, 6.0, 15.0])
    w = model_weights("proportional", np.array([1.0, 1.0, 0.0]), mu)
    assert w[2] == 0.0 and np.isclose(w[:2].mean(), 1.0) and np.isclose(w[0] / w[1], 1.0 / FLOOR / 100.0)
    with pytest.raises(ValueError, match="noise model is one of"):
        variance("gaussian", mu)
    from dolfinx_halo.studies.fit import Profile

    flat = Profile(R=np.linspace(0, 1, 10), intensity=np.ones(10), weight=np.ones(10))
    with pytest.raises(ValueError, match="noise model is one of"):  # refused before any steady solve
        fit([flat], "sphere", ["Gamma"], noise="gaussian")


def test_a_proportional_fit_weighs_by_the_models_means_not_the_data():
    """3 % proportional noise (seed 1): reweighted 3 times until theta moves by < 1e-6; the final
    weights are the model's at the estimate (within 1e-6: the last move; measured 6e-9); the
    truth within 3 standard errors (measured 0.67, 0.68, 0.37)."""
    data = synthetic_profile(TRUTH, points=60, noise=0.03, scale=250.0, seed=1, cells=400, model="proportional")
    result = fit([data], "sphere", ["Gamma", "V0", "alpha"], cells=100, starts=1, noise="proportional")
    assert result.noise == "proportional" and 1 <= result.reweightings <= 8
    problem = result.problem
    (A, _, _), = problem.state(result.theta)
    expected = model_weights("proportional", np.ones(60), result.scales[0] * A)
    assert np.allclose(problem.profiles[0].weight, expected, rtol=1e-6, atol=0.0)
    for name, value in result.estimates.items():
        assert abs(value - getattr(TRUTH, name)) < 3 * result.standard_errors[name], (name, value)


def test_fit_json_says_its_noise_model_and_95_percent_intervals(tmp_path):
    """Poisson counts on a background of 20 (seed 0): fit.json's `noise` and `interval_95`, each
    interval around its estimate and wider than the one-standard-error profile interval."""
    data = synthetic_profile(TRUTH, points=60, scale=300.0, seed=0, cells=400, model="poisson", offset=20.0)
    assert data.offset == 20.0
    result = api_fit([data], "sphere", ["Gamma", "V0", "alpha"], cells=100, starts=1, noise="poisson",
                     out=str(tmp_path / "f"))
    summary = json.loads((tmp_path / "f" / "fit.json").read_text())
    assert summary["noise"] == "poisson" and summary["reweightings"] == result.reweightings >= 1
    for name, (low, high) in summary["interval_95"].items():
        one = summary["profile_intervals"][name]
        assert low < one["low"] < summary["estimates"][name] < one["high"] < high, (name, low, one, high)


def test_the_blur_matrix_is_the_2d_gaussian_blur_of_the_interpolant():
    """Inside the droplet, far from its edge, the blur of r^2 is r^2 + 2 s^2 (the Laplacian of r^2
    in the plane is 4); of 1, 1; at the edge a step's blur is half its height."""
    from dolfinx_halo.studies.fit.sampling import blur_matrix

    nodes = np.linspace(0.0, 1.0, 2001)
    s = 0.02
    M = blur_matrix(nodes, np.array([0.0, 0.3, 0.6, 1.0]), s)
    assert np.allclose(M @ nodes ** 2, [2 * s ** 2, 0.09 + 2 * s ** 2, 0.36 + 2 * s ** 2, M[3] @ nodes ** 2],
                       rtol=0, atol=2e-6)
    ones = M @ np.ones_like(nodes)
    assert np.allclose(ones[:3], 1.0, atol=3e-5) and abs(ones[3] - 0.5) < 0.01  # (1.3e-5 at r = 0: the rule's)
    assert np.array_equal(blur_matrix(nodes, np.array([0.25]), 0.0) @ nodes, [0.25])


@pytest.mark.slow
def test_the_coverage_study_counts_what_its_replicates_say():
    """Six synthetic images (item 3's study; the 100-replicate numbers are docs/validation.md's):
    every replicate fitted, each fraction the mean of the replicates' own verdicts, each interval
    around its estimate; no z-score beyond 3 and coverage at least 4 of 6 (seed 7: 6, 6, 5 of 6,
    the largest |z| 2.07; with the model unblurred, 1 of 4 replicates covered Gamma, z ~ -3)."""
    from dolfinx_halo.studies.fit.coverage import coverage

    found = coverage(TRUTH, replicates=6, noise="poisson", seed=7)
    assert found["fitted"] == 6 and found["failed"] == 0 and len(found["rows"]) == 6
    for name, fraction in found["covered"].items():
        assert fraction == np.mean([row["covers"][name] for row in found["rows"]]) >= 4 / 6, (name, fraction)
        assert max(abs(row["z"][name]) for row in found["rows"]) < 3.0, name
        for row in found["rows"]:
            low, high = row["interval_95"][name]
            assert low < row["estimates"][name] < high


def test_the_velocitys_jacobian_is_the_difference_of_its_residuals():
    """The velocity rows of the exact Jacobian (the sensitivities' V, interpolated at the data)
    against central differences of the residuals (to 1e-5 of their size; the solves' tolerance)."""
    from dolfinx_halo.studies.fit.problem import Problem
    from dolfinx_halo.studies.fit.synthetic import synthetic_velocity

    data = synthetic_profile(TRUTH, points=30, noise=0.0, scale=1.0, cells=200)
    velocity = synthetic_velocity(TRUTH, points=20, noise=0.0, cells=200)
    names = ["Gamma", "V0", "alpha"]
    problem = Problem([data], "sphere", names, TRUTH, 100, velocities=[velocity])
    theta = np.array([np.log(getattr(TRUTH, n)) for n in names] + [0.0])
    J = problem.jacobian(theta)[30:]
    assert J.shape == (20, 4) and np.all(J[:, 3] == 0.0)  # V carries no scale
    assert np.max(abs(problem.residuals(theta)[30:])) < 2e-3 * TRUTH.V0  # 100 cells against 200
    for j in range(3):
        h = np.zeros(4)
        h[j] = 1e-5
        difference = (problem.residuals(theta + h)[30:] - problem.residuals(theta - h)[30:]) / 2e-5
        assert np.max(abs(difference - J[:, j])) <= 1e-5 * np.max(abs(J[:, j])), names[j]


def test_a_velocity_profile_tells_gamma_from_v0(tmp_path):
    """One density profile at 3 % noise of its maximum determines Gamma and V0 to 15-25 % only
    (seed 0: 14.7 %, 14.2 %); with a velocity profile (30 points, noise 3 % of V0) fitted jointly,
    to 1.1 % and 1.2 % (issue 41's target: 5 %), the truth within 3 of them (measured z 0.07,
    1.01). Through the command line: `--velocity FILE`, fit.json's `velocity`."""
    from dolfinx_halo.studies.fit import write_profile
    from dolfinx_halo.studies.fit.synthetic import synthetic_velocity

    from conftest import run_main

    data = synthetic_profile(TRUTH, points=60, noise=0.03, scale=250.0, seed=0, cells=400)
    velocity = synthetic_velocity(TRUTH, points=30, noise=0.03, seed=100, cells=400)
    alone = fit([data], "sphere", ["Gamma", "V0", "alpha"], cells=100, starts=1, profile_intervals=False)
    both = fit([data], "sphere", ["Gamma", "V0", "alpha"], cells=100, starts=1, profile_intervals=False,
               velocities=[velocity])
    for name in ("Gamma", "V0"):
        assert alone.standard_errors[name] / alone.estimates[name] > 0.1
        assert both.standard_errors[name] / both.estimates[name] < 0.05
        assert abs(both.estimates[name] - getattr(TRUTH, name)) < 3 * both.standard_errors[name], name
    write_profile(tmp_path / "d.csv", data)
    (tmp_path / "v.csv").write_text("r,v\n" + "".join(f"{r:.17g},{v:.17g}\n" for r, v in zip(velocity.R, velocity.intensity)))
    status, _, err = run_main("fit", "--profile", str(tmp_path / "d.csv"), "--velocity", str(tmp_path / "v.csv"),
                              "--cells", "100", "--starts", "1", "-q", "--out", str(tmp_path / "f"))
    assert status == 0, err
    summary = json.loads((tmp_path / "f" / "fit.json").read_text())
    (record,) = summary["velocity"]
    assert record["points"] == 30 and abs(record["V_at_outermost"] + summary["estimates"]["V0"]) < 1e-6
    assert (tmp_path / "f" / "velocity.png").stat().st_size > 10_000


def test_a_velocity_file_without_its_column_is_one_line_and_exit_2(tmp_path):
    from conftest import run_main

    (tmp_path / "p.csv").write_text("r,intensity\n" + "".join(f"{0.1 * k},{1 + k}\n" for k in range(10)))
    (tmp_path / "v.csv").write_text("r,velocity\n0.5,-0.3\n1.0,-0.8\n")
    status, _, err = run_main("fit", "--profile", str(tmp_path / "p.csv"), "--velocity", str(tmp_path / "v.csv"),
                              "--out", str(tmp_path / "f"))
    lines = err.strip().splitlines()
    assert status == 2 and len(lines) == 1 and "no 'v' column" in lines[0], err
    assert not (tmp_path / "f").exists()


def test_the_fits_band_carries_the_covariance_to_the_profile():
    """fit.png's band (report.model_band): the fitted s A at the data, and 1.96 sqrt(g C g^T) with
    g the derivatives of s A; checked against g from central differences of the states (h = 1e-4
    in ln: measured 3.8e-7 relative); narrower than the noise (60 points at 3 % of the maximum:
    measured at most 0.024 of max A, 0.42 of the noise's 1.96 sd)."""
    from dolfinx_halo.studies.fit.report import model_band

    data = synthetic_profile(TRUTH, points=60, noise=0.03, seed=0, cells=400)
    result = fit([data], "sphere", ["Gamma", "V0", "alpha"], Parameters(M=0.0, B=0.0), profile_intervals=False)
    (mean, half), = model_band(result)
    problem, theta = result.problem, np.array(result.theta, float)
    s = problem.scales(theta)[0]
    assert np.allclose(mean, s * problem.state(theta)[0][0], rtol=1e-12)
    g = []
    for j in range(len(theta)):
        e = np.zeros(len(theta))
        e[j] = 1e-4
        plus, minus = (problem.scales(theta + d)[0] * problem.state(theta + d)[0][0] for d in (e, -e))
        g.append((plus - minus) / 2e-4)
    g = np.array(g).T
    direct = 1.96 * np.sqrt(np.einsum("ij,jk,ik->i", g, np.asarray(result.stats["covariance"]), g))
    assert np.allclose(half, direct, rtol=1e-4)
    assert 0 < half.max() < 0.6 * 1.96 * 0.03 * mean.max()
