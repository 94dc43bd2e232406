"""FRAP (issue 41, item 4): the recovery of a bleached region of a radial steady state, its
derivation checked against an independent transport of the bleached density, the alpha = 0
closed form, and its fit (`fit --frap`), which measures the turnover."""

import json

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from conftest import run_cli

from dolfinx_halo.parameters import Parameters
from dolfinx_halo.studies.fit import fit, synthetic_profile, synthetic_recovery, write_profile
from dolfinx_halo.studies.fit.problem import Problem
from dolfinx_halo.studies.fit.synthetic import steady_model
from dolfinx_halo.studies.frap import feet, half_time, recovery

pytestmark = pytest.mark.one_process(reason="radial states on each process alone")

TRUTH = Parameters(alpha=0.15, Gamma=3.1, V0=0.8, M=0.0, B=0.0)


def _state(params, cells=400):
    m = steady_model(params, "sphere", cells)
    return (m.Q.tabulate_dof_coordinates()[:, 0], m.A.x.array.copy(),
            m.V.function_space.tabulate_dof_coordinates()[:, 0], m.V.x.array.copy())


def test_the_feet_are_the_characteristics_followed_back():
    """The closed-form feet against DOP853 (rtol 1e-12) on a V that changes sign (backward motion
    both ways, a stagnation point at R = 0.5, the boundary reached): within 1e-6 (measured 1.5e-7)."""
    R = np.sort(np.concatenate([np.linspace(0, 1, 401), np.random.default_rng(0).uniform(0, 1, 300)]))
    V = 3 * R * (R - 0.5) * (R - 1.0) - 0.2 * R
    t = np.linspace(0, 4, 50)
    for R0 in (0.1, 0.3, 0.45, 0.55, 0.95):
        sol = solve_ivp(lambda s, X: -np.interp(X, R, V), (0, 4), [R0], rtol=1e-12, atol=1e-14, dense_output=True,
                        method="DOP853", events=[lambda s, X: X[0] - 1.0])
        ref = np.where(t <= sol.t[-1], sol.sol(np.minimum(t, sol.t[-1]))[0], 1.0)
        assert np.max(np.abs(feet(R, V, R0, t) - np.minimum(ref, 1.0))) < 1e-6, R0


def _upwind(R, A, R_V, V, d, Gamma, region, times, N):
    """dG/dT + div(V G) = -Gamma G by first-order upwind finite volumes in w = R^d (u = d R^(d-1) V), G = A on
    the region at T = 0, G = 0 flowing in at R = 1: an independent transport of the bleached density."""
    edges = np.linspace(0, 1, N + 1)
    wc, dw = 0.5 * (edges[1:] + edges[:-1]), 1.0 / N
    o = np.argsort(R_V)
    u = d * edges ** ((d - 1) / d) * np.interp(edges ** (1 / d), R_V[o], V[o])
    o = np.argsort(R)
    Ac = np.interp(wc ** (1 / d), R[o], A[o])
    inside = (wc > region[0] ** d) & (wc < region[1] ** d)
    G, total, t, out = np.where(inside, Ac, 0.0), np.sum(Ac[inside]) * dw, 0.0, []
    step = 0.4 * dw / np.max(np.abs(u))
    for T in times:
        while t < T - 1e-15:
            dt = min(step, T - t)
            flux = np.zeros(N + 1)
            flux[1:-1] = np.where(u[1:-1] > 0, u[1:-1] * G[:-1], u[1:-1] * G[1:])
            flux[-1] = u[-1] * G[-1] if u[-1] > 0 else 0.0
            G = G - dt / dw * (flux[1:] - flux[:-1]) - dt * Gamma * G
            t += dt
        out.append(1.0 - np.sum(G[inside]) * dw / total)
    return np.array(out)


def test_the_recovery_is_the_transport_of_the_bleached_density():
    """With bulk assembly (B = 0.3, which the dark mass does not see) and a halo: the closed form
    against the upwind transport on 2000 and 8000 volume cells. Measured: spot 3.1e-5 -> 7.7e-6,
    shell 6.9e-3 -> 1.2e-3, outer shell 7.4e-4 -> 1.5e-5 (first order and better at the bleach's
    edges); asserted: within 2.5e-3 on 8000 cells and falling at least 3 x."""
    p = Parameters(alpha=0.1, Gamma=2.5, V0=1.0, M=0.0, B=0.3, nu=1.0)
    R, A, R_V, V = _state(p)
    times = np.linspace(0.05, 0.6, 12)
    for region in ((0.0, 0.25), (0.45, 0.6), (0.7, 0.9)):
        F = recovery(R, A, R_V, V, 3, p.Gamma, region, times)
        coarse, fine = (np.max(np.abs(F - _upwind(R, A, R_V, V, 3, p.Gamma, region, times, N))) for N in (2000, 8000))
        assert fine < 2.5e-3 and fine < coarse / 3, (region, coarse, fine)


def test_a_central_spot_in_inward_flow_recovers_by_the_turnover_alone():
    """Nothing leaves a central spot where the flow is inward: F = 1 - exp(-Gamma T) to rounding, and
    its half time ln 2 / Gamma (to 1e-12); a shell (0.4, 0.7) recovers faster, it empties inward
    too (measured 0.877 of that time)."""
    R, A, R_V, V = _state(TRUTH, 200)
    t = np.linspace(0.0, 1.5, 31)
    assert np.all(V[(R_V > 0) & (R_V <= 0.3)] < 0)
    assert np.max(np.abs(recovery(R, A, R_V, V, 3, TRUTH.Gamma, (0.0, 0.3), t) - (1 - np.exp(-TRUTH.Gamma * t)))) < 1e-13
    assert abs(half_time(R, A, R_V, V, 3, TRUTH.Gamma, (0.0, 0.3), 2.0) - np.log(2) / TRUTH.Gamma) < 1e-12
    assert half_time(R, A, R_V, V, 3, TRUTH.Gamma, (0.4, 0.7), 2.0) < 0.95 * np.log(2) / TRUTH.Gamma  # (0.877)


def test_the_inelastic_recovery_equals_its_closed_form():
    """alpha = M = 0: V = -V0 R, so X_-T(R) = R exp(V0 T), and A is exact: the recovery of a shell
    from the 400-cell state against the exact one within 1e-5 (measured 2.4e-7)."""
    from scipy.integrate import quad

    p = Parameters(alpha=0.0, Gamma=2.5, V0=0.6, M=0.0, B=0.3)
    R, A, R_V, V = _state(p)
    c = p.B / (p.Gamma - 3 * p.V0)

    def m(a, b) -> float:
        return quad(lambda r: (c + (1 - c) * r ** (p.Gamma / p.V0 - 3)) * r * r, a, b, epsabs=1e-14)[0]
    t, (R1, R2) = np.linspace(0.0, 0.6, 13), (0.5, 0.8)
    exact = [1 - np.exp(-p.Gamma * s) * m(min(1, R1 * np.exp(p.V0 * s)), min(R2, R2 * np.exp(p.V0 * s)))
             / m(R1, R2) if R1 * np.exp(p.V0 * s) < R2 else 1.0 for s in t]
    assert np.max(np.abs(recovery(R, A, R_V, V, 3, p.Gamma, (R1, R2), t) - exact)) < 1e-5


def test_the_recovery_rows_of_the_jacobian_equal_central_differences():
    """A shell (0.4, 0.7), where F depends on Gamma, V0 and alpha: the FRAP rows of the exact
    Jacobian against central differences of the residuals (h = 1e-4 in ln): within 1e-6 relative
    (measured 2.5e-9, 1.6e-8, 1.7e-9)."""
    prof = synthetic_profile(TRUTH, points=30, noise=0.03, seed=0, cells=400)
    rec = synthetic_recovery(TRUTH, (0.4, 0.7), points=20, noise=0.02, seed=0, cells=400)
    problem = Problem([prof], "sphere", ["Gamma", "V0", "alpha"], Parameters(alpha=0.15, Gamma=3.0, V0=0.85, M=0, B=0),
                      200, recoveries=[rec])
    theta = np.array([np.log(3.0), np.log(0.85), np.log(0.15), 0.0])
    J, n = problem.jacobian(theta), len(prof.R)
    for j in range(3):
        e = np.zeros(4)
        e[j] = 1e-4
        fd = (problem.residuals(theta + e) - problem.residuals(theta - e)) / 2e-4
        assert np.max(np.abs(fd[n:] - J[n:, j])) < 1e-6 * np.max(np.abs(J[n:, j])), j


def test_frap_measures_the_turnover_and_with_the_density_tells_gamma_from_v0(tmp_path):
    """60 density points at 3 % and 40 FRAP points of a central spot at 0.02: Gamma and V0 to 0.9 %
    and 1.25 % (the density alone: 14.7 % and 14.2 %), within 3 standard errors of the truth
    (measured z -1.0 and 0.6). The command line writes fit.json's `recovery` and recovery.png;
    bad FRAP input and an outward velocity are one line and exit 2."""
    prof = synthetic_profile(TRUTH, points=60, noise=0.03, seed=0)
    rec = synthetic_recovery(TRUTH, (0.0, 0.3), points=40, noise=0.02, seed=0)
    result = fit([prof], "sphere", ["Gamma", "V0", "alpha"], Parameters(M=0, B=0), recoveries=[rec])
    for name in ("Gamma", "V0"):
        est, se = result.estimates[name], result.standard_errors[name]
        assert se / est < 0.02 and abs(est - getattr(TRUTH, name)) < 3 * se, (name, est, se)
    write_profile(tmp_path / "d.csv", prof)
    (tmp_path / "f.csv").write_text("t,F\n" + "".join(f"{a:.17g},{b:.17g}\n" for a, b in zip(rec.t, rec.F)))
    (tmp_path / "v.csv").write_text("r,v\n0.5,-0.1\n1.0,0.3\n")
    base = ["fit", "--profile", tmp_path / "d.csv", "--fix", "M=0,B=0"]
    run = run_cli(*base, "--frap", tmp_path / "f.csv", "--out", tmp_path / "fit")
    assert run.returncode == 0, run.stderr
    summary = json.loads((tmp_path / "fit" / "fit.json").read_text())
    assert summary["recovery"][0]["region"] == [0.0, 0.3] and summary["recovery"][0]["points"] == 40
    assert abs(summary["estimates"]["Gamma"] - result.estimates["Gamma"]) < 1e-6 * result.estimates["Gamma"]
    assert (tmp_path / "fit" / "recovery.png").exists()
    for extra, words in ((["--frap", tmp_path / "f.csv", "--frap-region", "0.5,0.2"], "bleached region"),
                         (["--frap", tmp_path / "f.csv", "--frap-region", "x"], "--frap-region takes"),
                         (["--frap", tmp_path / "d.csv"], "t,F"),
                         (["--velocity", tmp_path / "v.csv"], "outward flow at the edge")):
        bad = run_cli(*base, *extra, "--out", tmp_path / "bad")
        assert bad.returncode == 2 and words in bad.stderr and len(bad.stderr.strip().splitlines()) == 1, bad.stderr


def test_a_bleached_spot_over_a_singular_centre_is_refused():
    """Where the centre is singular (alpha = 0, d V0 = 3 > Gamma = 1: A ~ r^-2 with a core the
    graded mesh leaves out) a bleached spot holds the core's mass, which the recovery does not model:
    the state is refused (SolverError), as a profile point inside the core is."""
    from dolfinx_halo.solvers import SolverError
    from dolfinx_halo.studies.fit import Profile
    from dolfinx_halo.studies.fit.recovery import Recovery

    R = np.linspace(0.2, 1.0, 20)
    profile = Profile(R=R, intensity=R, weight=np.ones(20))
    spot = Recovery(np.linspace(0.1, 1.0, 5), np.linspace(0.2, 0.9, 5), np.ones(5), (0.0, 0.3))
    problem = Problem([profile], "sphere", ["Gamma"], Parameters(alpha=0.0, Gamma=1.0, V0=1.0, M=0, B=0), 200,
                      recoveries=[spot])
    with pytest.raises(SolverError, match="bleached region holds its core"):
        problem.state(np.zeros(2))
    shell = Problem([profile], "sphere", ["Gamma"], Parameters(alpha=0.0, Gamma=1.0, V0=1.0, M=0, B=0), 200,
                    recoveries=[Recovery(spot.t, spot.F, spot.weight, (0.4, 0.7))])
    assert len(shell.state(np.zeros(2))) == 1  # a shell away from the core is modelled
