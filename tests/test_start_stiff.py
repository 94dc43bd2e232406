"""The march where dense elastic material makes it stiff: the Rosenbrock step and its
structured solve, and the exponential focusing it reaches (against the strain law's rate)."""

import numpy as np
import pytest

from dolfinx_halo.exact import focusing_rate
from dolfinx_halo.parameters import Parameters
from dolfinx_halo.start import laws
from dolfinx_halo.start.characteristics import STIFF, Characteristics
from dolfinx_halo.start.integrator import structured_solve
from dolfinx_halo.start.outcome import what_the_start_does

formulas = pytest.mark.one_process(reason="numpy on every rank alike")


@formulas
def test_structured_solve_is_the_dense_solve():
    rng = np.random.default_rng(3)
    n = 7
    blocks, F, c = rng.normal(size=(n, 3, 3)), rng.normal(size=3 * n), rng.normal(size=3 * n)
    J = np.outer(F, c)
    for i in range(n):
        idx = [i, n + i, 2 * n + i]  # the layout (x_1..x_n, a_1..a_n, b_1..b_n)
        J[np.ix_(idx, idx)] += blocks[i]
    r = rng.normal(size=3 * n)
    z = structured_solve(blocks, F, c, 0.1, r)
    assert np.allclose(z, np.linalg.solve(np.eye(3 * n) - 0.1 * J, r), rtol=1e-10, atol=1e-12)


@formulas
def test_the_stiffness_bound_holds_and_decides_as_the_eigenvalues_do():
    """rate_bounds is at least each block's spectral radius (random blocks of widely different
    scales, the march's case), and the march's stiff() gives the decision of all the blocks'
    eigenvalues at every step size tried."""
    from dolfinx_halo.start.integrator import rate_bounds

    rng = np.random.default_rng(7)
    n = 400
    y = 10.0 ** rng.uniform(-8, 2, size=(n, 3))
    blocks = rng.normal(size=(n, 3, 3)) * y[:, :, None] / y[:, None, :] * 10.0 ** rng.uniform(-2, 4, size=(n, 1, 1))
    rho = np.max(np.abs(np.linalg.eigvals(blocks)), axis=1)
    assert np.all(rate_bounds(blocks, y[:, 0], y[:, 1], y[:, 2]) >= rho * (1 - 1e-12))
    march, s = _march_state(Parameters(alpha=1.0, Gamma=0.5, V0=2.0, M=5.0, nu=2.2, e_b=20.0))
    J = march.jacobian(s, np.concatenate([s.x, s.a, s.b]))
    fastest = float(np.max(np.abs(np.linalg.eigvals(J[0]))))
    for dt in fastest ** -1 * np.array([0.5, 2.0, 2.9, 3.1, 10.0]):
        stiff, given = march.stiff(s, float(dt))
        assert stiff == (fastest * min(dt, march.period) > STIFF) and (given is not None) == stiff, dt


def _march_state(params, d=3, steps=20):
    """A march's state a few explicit steps after the uniform start (the boundary cell filling)."""
    march = Characteristics(params, d, cells=10, rtol=1e-10)
    s = march.start()
    for _ in range(steps):
        y, err = march.step(s, 1e-4)
        assert err <= 1.0
        n = len(s.x)
        s.x, s.a, s.b, s.t = y[:n], y[n:2 * n], y[2 * n:], s.t + 1e-4
    return march, s


@formulas
def test_rosenbrock_step_is_second_order_and_stable_when_stiff():
    """The compiled Rosenbrock step on the march's laws: its local error falls 8-fold per
    halved step (against Dormand-Prince at tiny steps), and a step 100 times the fastest
    relaxation time stays bounded (L-stable)."""
    march, s = _march_state(Parameters(alpha=0.5, Gamma=1.0, V0=0.5, M=1.0, nu=1.0, e_b=2.0))
    y0 = np.concatenate([s.x, s.a, s.b])
    J = march.jacobian(s, y0)

    def reference(dt, substeps=2000):
        y = y0.copy()
        for _ in range(substeps):
            y = laws.dp54(y, dt / substeps, 1e-10, s.inverted, march.P)[0]
        return y

    errors = [np.max(np.abs(laws.rosenbrock23(y0, dt, 1e-6, s.inverted, march.P, *J)[0] - reference(dt)))
              for dt in (0.02, 0.01)]
    assert 6.0 < errors[0] / errors[1] < 10.0  # local error O(dt^3)
    stiff, s = _march_state(Parameters(alpha=200.0, Gamma=1.0, V0=0.5, M=1.0, nu=1.0, e_b=2.0))
    y0 = np.concatenate([s.x, s.a, s.b])
    blocks, F, c = stiff.jacobian(s, y0)
    fastest = float(np.max(np.abs(np.linalg.eigvals(blocks))))
    assert fastest > 100.0
    y, _ = laws.rosenbrock23(y0, 100.0 / fastest, 1e-6, s.inverted, stiff.P, blocks, F, c)
    assert np.all(np.isfinite(y)) and np.max(np.abs(y)) < 10.0 * np.max(np.abs(y0))


@formulas
def test_the_start_focuses_at_the_rate_of_the_strain_law():
    """nu = 1, cylinder, quadratic law: dense material sits at alpha (e* - 1) = M and is
    compressed at (e* - 1)^2 / e*, so max A grows like exp(((e* - 1)^2 / e* - Gamma) t) at the
    centre: no finite T*, no bounded steady state (the march goes through it stiffly)."""
    p = Parameters(alpha=0.4, Gamma=0.1, V0=0.33, M=4.2, nu=1.0, relaxation="quadratic")
    fate = what_the_start_does(p, 2)
    assert fate["kind"] == "focusing" and fate["where"] == "centre"
    exact = focusing_rate(p)  # the asymptote the rate at max A = 1e5 approaches
    assert abs(fate["growth_rate"] - exact) <= 1e-3 * exact
    assert fate["growth_rate_error"] < 1e-3 * exact
    assert focusing_rate(Parameters(alpha=0.4, Gamma=0.1, V0=0.33, M=4.2, nu=1.4)) is None


def test_a_steady_search_that_fails_is_answered_by_the_focusing_of_the_start():
    """A stress case of the paper's box (strip, nu 1, quadratic law) whose Newton and PTC fail:
    no bounded steady state exists, the start focuses at the centre; the run says so (exit 3's
    status, the diagnosis with its converged rate), not 'solver failure'."""
    from dolfinx_halo.case import Case
    from dolfinx_halo.driver.probe import diagnosis_in_words
    from dolfinx_halo.simulation import run

    p = Parameters(alpha=0.396256, Gamma=0.102719, V0=0.334957, M=4.21189, B=0.529606, nu=1.0, e_b=0.332428,
                   relaxation="quadratic")
    s = run(Case(geometry="strip", cells=40, steady=True, params=p), log=lambda *a, **k: None).summary
    d = s["diagnosis"]
    assert s["status"] == "not_steady" and d["kind"] == "focusing" and d["method"] == "characteristics"
    assert d["where"] == "centre" and abs(d["growth_rate"] / focusing_rate(p) - 1) < 1e-3
    assert "grows without bound at the centre" in diagnosis_in_words(d)
