"""Foci (issue 27): what a singular centre holds, counted in the whole-droplet
numbers; the centre's regime and its local law against the fitted exponents."""

import numpy as np
import pytest

from dolfinx_halo import Case, Parameters, run
from dolfinx_halo.centre import centre_report, fit_power, law_disagreement

QUIET = dict(log=lambda *a: None)
#: the issue's example: myosin drives a singular centre (alpha = 0, nu = 0)
MYOSIN = dict(alpha=0.0, Gamma=0.0525571, V0=2.37896, M=0.327534, B=0.0, nu=0.0)


@pytest.mark.parametrize("geometry,d", [("strip", 1), ("cylinder", 2), ("sphere", 3)])
def test_a_myosin_focus_is_counted_in_the_means_and_follows_its_law(geometry, d):
    """The means include what flows into the centre (before: mean e 2.18, 2.75, 3.107
    against 3.38, 5.76, 8.137): within 1e-3 of the exact (d V0 + B) / Gamma and
    1 + d V0 e_b (measured 5e-5 to 4e-4); the regime is the myosin one, A, e ~ r^(-d/2),
    V ~ r^(1 - d/2), fitted within 2 % (measured 0.8 %, 0.04 %, 0.8 %)."""
    p = Parameters(**MYOSIN)
    s = run(Case(geometry=geometry, cells=40, steady=True, params=p, stability=False, diagnose=False),
            **QUIET).summary
    assert s["status"] == "steady", s["message"]
    assert abs(s["mean_A"] / ((d * p.V0 + p.B) / p.Gamma) - 1) < 1e-3
    assert abs(s["mean_e"] / (1 + d * p.V0 * p.e_b) - 1) < 1e-3
    core = s["core_content"]
    assert core["e"] > 0.2 * s["mean_e"] * s["volume"]  # the centre holds a fifth or more of the strain
    c = s["centre"]
    assert c["singular"] and c["regime"] == "myosin" and c["law_agrees"], c
    for name, want in (("A", -d / 2), ("e", -d / 2), ("V", 1 - d / 2)):
        assert c[f"{name}_exponent_predicted"] == want
        assert abs(c[f"{name}_exponent"] - want) <= 0.02 * max(1, abs(want)), (name, c)


def test_a_slowly_integrable_strain_is_counted_whole():
    """alpha = 0, M = 0, e ~ r^-2.84 in the sphere: the mesh alone held 15.32 of the
    exact mean 19.99; whole-droplet mean e within 1e-3 (measured 4e-4)."""
    p = Parameters(alpha=0.0, Gamma=10.82, V0=6.33, M=0.0, B=0.0)
    s = run(Case(geometry="sphere", cells=40, steady=True, params=p, stability=False, diagnose=False),
            **QUIET).summary
    assert s["status"] == "steady" and s["centre"]["regime"] == "stagnation"
    assert abs(s["mean_e"] / (1 + 3 * p.V0) - 1) < 1e-3 and abs(s["mean_A"] / (3 * p.V0 / p.Gamma) - 1) < 1e-3


def test_the_exponent_of_a_law_with_a_constant_is_fitted_from_its_slope():
    """u = c + C r^p: ln u's slope hides p behind c; |du/dr|'s gives it (p = -0.09,
    the weakly singular e of d V0 / Gamma = 1.1 in the strip, fitted -0.157 before)."""
    r = np.geomspace(1e-4, 1.0, 400)
    for p in (-0.0909, -1.5, 2.0):
        _, fitted = fit_power(r, -0.7 + 2.0 * r ** p)
        assert abs(fitted - p) < 1e-3, (p, fitted)


def test_only_fitted_singular_fields_and_the_flow_are_held_to_the_law():
    """A regular e (predicted exponent > 0) and an A whose fit failed are no evidence
    against the law (demo_drugs' phalloidin f = 0.3: A ~ r^-0.027 unfitted, e's slope
    0.43 set by its coupling to A, not 0.96)."""
    c = {"A_exponent": float("nan"), "A_exponent_predicted": -0.027, "e_exponent": 0.43,
         "e_exponent_predicted": 0.96, "V_exponent": 1.003, "V_exponent_predicted": 1.0}
    assert abs(law_disagreement(c) - 0.003) < 1e-9


def test_a_law_that_the_fit_does_not_follow_is_not_agreed():
    """A profile whose flow is the myosin one but whose A falls off as r^-1 in the
    strip (not r^-1/2): the gap is 50 %, the law does not agree."""
    r = np.geomspace(1e-4, 1.0, 400)
    profile = {"r": r, "A": r ** -1.0, "e": r ** -0.5, "V": -(r ** 0.5)}
    c = centre_report(profile, Parameters(**MYOSIN), 1)
    assert c["regime"] == "myosin" and c["singular"] and not c["law_agrees"]
    assert abs(c["law_disagreement"] - 0.5) < 1e-3  # |-1 - (-1/2)| / max(1, 1/2)
