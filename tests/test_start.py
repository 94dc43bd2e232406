"""What the uniform start does: the parcel march (dolfinx_halo.start) against the
exact inelastic collapse, mass balance and the exact steady state, and the run's
reached_from_start."""

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from dolfinx_halo.case import Case
from dolfinx_halo.exact import collapse_alpha0, density_alpha0, mean_density_in_time
from dolfinx_halo.parameters import Parameters
from dolfinx_halo.simulation import run
from dolfinx_halo.start.characteristics import Characteristics
from dolfinx_halo.start.outcome import follow, profile, what_the_start_does

formulas = pytest.mark.one_process(reason="numpy on every rank alike")


def bernoulli_collapse(Gamma, V0, M, d):
    """B = 0: u = 1 / A of the material present at T = 0 is linear, u' = u (Gamma + c) - M,
    so u = exp(P) (1 - M int_0^t exp(-P)), P = int_0^t Gamma + c; T* is where the bracket is 0."""
    a_inf = d * V0 / Gamma

    def P(t):
        return (Gamma - d * V0) * t + M * (a_inf * t + (1 - a_inf) * (1 - np.exp(-Gamma * t)) / Gamma)

    return brentq(lambda T: 1.0 - M * quad(lambda s: np.exp(-P(s)), 0, T, epsabs=1e-14)[0], 1e-6, 20.0,
                  xtol=1e-13)


@formulas
def test_the_exact_collapse_is_the_bernoulli_root_where_the_centre_goes_first():
    for d in (2, 3):
        exact = collapse_alpha0(0.5, 0.3, 8.0, d=d)
        assert exact["tau"] == 0.0
        assert abs(exact["t_star"] - bernoulli_collapse(0.5, 0.3, 8.0, d)) < 1e-8


@formulas
@pytest.mark.parametrize("d, Gamma, V0, M, B, where", [(3, 0.5, 0.3, 8.0, 0.0, "centre"),
                                                       (2, 0.5, 0.3, 8.0, 0.0, "centre"),
                                                       (1, 0.5, 0.3, 8.0, 0.0, "shell"),
                                                       (3, 1.0, 1.0, 5.0, 1.0, "centre"),
                                                       (1, 2.0, 1.0, 3.0, 0.0, "shell")])
def test_blow_up_times_within_half_a_percent_and_their_error_covers_it(d, Gamma, V0, M, B, where):
    exact = collapse_alpha0(Gamma, V0, M, B, d)
    fate = what_the_start_does(Parameters(alpha=0.0, Gamma=Gamma, V0=V0, M=M, B=B), d)
    assert fate["kind"] == "collapse" and fate["where"] == where
    miss = abs(fate["blow_up_time"] - exact["t_star"])
    assert miss <= 5e-3 * exact["t_star"] and miss <= fate["blow_up_time_error"]
    assert fate["time_error"] < fate["space_error"] or fate["time_error"] < 1e-10
    g_miss = abs(fate["t_growth"] - exact["t_growth"])
    assert g_miss <= 5e-3 * exact["t_growth"] and g_miss <= fate["t_growth_error"]
    assert abs(fate["exponent"] - 1.0) < 0.05  # A ~ (T* - T)^-1 along the characteristic
    if where == "shell":  # the parcel that blows up first entered when the exact one did
        assert abs(fate["born"] - exact["tau"]) < 0.02 and 0 < fate["R"] < 1


@formulas
def test_the_march_keeps_the_exact_mass_balance():
    """<A>(t) = A_inf + (1 - A_inf) exp(-Gamma t) for any alpha, M (unit ball)."""
    p = Parameters(alpha=0.5, Gamma=1.5, V0=0.7, M=1.0, B=0.3, nu=1.0)
    for d in (1, 2, 3):
        march = Characteristics(p, d, cells=200, rtol=1e-9)
        s = march.start()
        for T in (0.5, 2.0):
            march.advance(s, T)
            mean_A, _ = march.mean(s)
            assert abs(mean_A - mean_density_in_time(T, p.Gamma, p.V0, p.B, d)) < 1e-4


@formulas
def test_the_start_settles_to_the_exact_inelastic_steady_state():
    p = Parameters(alpha=0.0, Gamma=2.5, V0=0.5, M=0.0)
    m = follow(p, 3, cells=200, rtol=1e-8)
    assert m["kind"] == "settles"
    r = np.linspace(0.05, 1.0, 60)
    A = profile(m["state"], 3, r)[0]
    assert np.max(np.abs(A - density_alpha0(r, 2.5, 0.5, d=3))) < 2e-3


@formulas
def test_exponential_growth_into_a_singular_centre_is_no_blow_up():
    """alpha = 0, M = 0, d V0 > Gamma: A grows like exp((d V0 - Gamma) t) at the centre,
    without end but never in finite time: the start settles (to A ~ r^(Gamma/V0 - d))."""
    fate = what_the_start_does(Parameters(alpha=0.0, Gamma=1.0, V0=1.0, M=0.0), 3)
    assert fate["kind"] == "settles"
    keep = fate["profile_r"] >= 0.1
    exact = density_alpha0(fate["profile_r"][keep], 1.0, 1.0, d=3)
    assert np.max(np.abs(fate["profile_A"][keep] / exact - 1.0)) < 0.02


def test_a_halo_is_reached_from_the_start():
    case = Case(geometry="sphere", cells=60, steady=True, params=Parameters(alpha=0.1, Gamma=2.5, V0=1.0))
    result = run(case)
    s = result.summary
    assert s["status"] == "steady" and s["reached_from_start"] is True and s["from_start"]["kind"] == "settles"
    assert s["from_start"]["difference"] < 0.02


def test_a_steady_state_the_start_never_reaches_is_no_answer():
    """The issue's cylinder: a singular steady centre exists, but the start blows up first."""
    case = Case(geometry="cylinder", cells=40, steady=True,
                params=Parameters(alpha=0.0, Gamma=1.0, V0=1.0, M=6.0, B=0.5))
    result = run(case)
    s = result.summary
    assert s["reached_from_start"] is False and s["status"] == "unresolved"
    assert "reached_from_start" in s["failed_checks"]
    d = s["diagnosis"]
    assert d["kind"] == "collapse" and d["method"] == "characteristics"
    assert abs(d["blow_up_time"] - collapse_alpha0(1.0, 1.0, 6.0, 0.5, 2)["t_star"]) <= d["blow_up_time_error"]


def test_from_start_off_and_other_geometries_say_why_it_is_null():
    case = Case(geometry="sphere", cells=40, steady=True, from_start=False,
                params=Parameters(alpha=0.1, Gamma=2.5, V0=1.0))
    s = run(case).summary
    assert s["reached_from_start"] is None and "from_start is off" in s["from_start_reason"]


def test_the_quadratic_law_gives_mean_e_for_a_regular_state():
    p = Parameters(alpha=0.342584, Gamma=19.0075, V0=0.0123979, nu=2.5, relaxation="quadratic")
    s = run(Case(geometry="sphere", cells=40, steady=True, params=p)).summary
    assert s["status"] == "steady" and s["mean_e"] is not None and s["mean_e_reason"] is None
    assert abs(s["mean_e"] - 1.0) < 0.5


@formulas
@pytest.mark.parametrize("d", [1, 2, 3])
def test_the_myosin_focus_of_test_foci_is_not_what_the_start_reaches(d):
    """alpha = 0, Gamma 0.053, V0 2.38, M 0.33: a singular steady centre (A ~ r^(-d/2)) exists,
    but along the centre's characteristic dA/dt ~ M A^2: the start blows up first, at the
    exact time."""
    p = dict(Gamma=0.0525571, V0=2.37896, M=0.327534)
    fate = what_the_start_does(Parameters(alpha=0.0, nu=0.0, **p), d)
    exact = collapse_alpha0(p["Gamma"], p["V0"], p["M"], 0.0, d)
    assert fate["kind"] == "collapse" and fate["where"] == "centre"
    assert abs(fate["blow_up_time"] - exact["t_star"]) <= max(fate["blow_up_time_error"], 1e-9 * exact["t_star"])


@formulas
def test_a_start_that_goes_elsewhere_is_the_runs_diagnosis_in_words():
    from dolfinx_halo.driver.probe import diagnosis_in_words

    words = diagnosis_in_words({"method": "characteristics", "kind": "settles",
                                "reason": "the start settles to another state (peak A = 2 at R = 0.3)"})
    assert words == "what the uniform start does: the start settles to another state (peak A = 2 at R = 0.3)"
    fate = what_the_start_does(Parameters(alpha=0.0, Gamma=0.5, V0=0.3, M=8.0), 3)
    words = diagnosis_in_words({"method": "characteristics", **fate})
    assert words.startswith("collapse: the uniform start blows up at the centre at T* = 0.61779 +- ")
