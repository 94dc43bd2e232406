"""Foci: what a singular centre holds, counted in the whole-droplet
numbers; the centre's regime and its local law against the fitted exponents."""

from dataclasses import replace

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
    # the steady state itself (the uniform start blows up before it: tests/test_start.py)
    s = run(Case(geometry=geometry, cells=40, steady=True, params=p, stability=False, diagnose=False,
                 from_start=False), **QUIET).summary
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


# -- meshes that follow the solution, and the probe on them ------------------------
def test_the_focused_and_edge_graded_radial_meshes_halve_with_the_cells():
    """The focused mesh starts at R = 0 with a cell FOCUS_CELL_AT_40 * 40 / cells; a
    graded or focused mesh for a thin layer ends at R = 1 with a cell
    min(1, w / EDGE_RESOLUTION) / cells; neighbouring cells differ by at most the
    grading (and the last by at most a factor of two); twice the cells halve both ends."""
    from types import SimpleNamespace

    from dolfinx_halo.geometry.radial import EDGE_GRADING, EDGE_RESOLUTION, FOCUS_CELL_AT_40, GRADING, SPHERE

    thin = SimpleNamespace(V0=0.01, Gamma=10.0)  # a layer w = 1e-3
    for mesh in ("focused", "graded"):
        g = SPHERE.meshed(mesh).resolving_layer(thin)
        for cells in (40, 80):
            x = g.nodes(cells)
            h = np.diff(x)
            assert np.all(h > 0) and x[-1] == 1.0
            assert np.isclose(h[-1], 1e-3 / EDGE_RESOLUTION / cells, rtol=0.6)  # the last cell: 0.5-1.5 of its size
            assert g.h_boundary(cells) == pytest.approx(1e-3 / EDGE_RESOLUTION / cells)
            assert np.max(h) <= 1.0 / cells * (1 + 1e-9)
            ratios = h[1:] / h[:-1]
            assert np.all(ratios[:-1] <= max(GRADING, EDGE_GRADING) + 1e-9)
            assert np.all(ratios[:-1] >= 2 - EDGE_GRADING - 1e-9)  # toward R = 1: h(x + h) / h(x) = 2 - q_edge
            if mesh == "focused":
                assert x[0] == 0.0 and h[0] == pytest.approx(FOCUS_CELL_AT_40 * 40 / cells)
    assert SPHERE.meshed("focused").resolving_layer(SimpleNamespace(V0=1.0, Gamma=1.0)).h_boundary(40) == 1 / 40


def test_bdf2_on_the_focused_mesh_follows_the_exact_centre():
    """alpha = 0, M = 0, sphere, Gamma = V0 = 1 from A = 1: inside the front from R = 1
    (at R = exp(-T)) A stays uniform, A(0, T) = exp((3 V0 - Gamma) T). On the focused
    mesh (first cell 1e-6) to T = 2: within 1 % (measured 0.38 %; the chord iterations
    used to reuse the Jacobian of the first, 3e-8 long step: A 108 and -103 at T = 1)."""
    from dolfinx_halo.driver.strategies import BDF2
    from dolfinx_halo.evaluation import radial_profile
    from dolfinx_halo.geometry import get_geometry
    from dolfinx_halo.model import Model
    from mpi4py import MPI

    p = Parameters(alpha=0.0, M=0.0, Gamma=1.0, V0=1.0, B=0.0)
    model = Model(get_geometry("sphere").meshed("focused"), p, 40, comm=MPI.COMM_SELF)
    model.set_initial_state()
    result = BDF2(T=2.0, rtol=1e-4).run(model)
    assert result.status == "completed", result.message
    prof = radial_profile({"A": model.A})
    assert abs(prof["A"][0] / np.exp(4.0) - 1) < 0.01
    assert np.min(prof["A"]) > 0.99


@pytest.mark.one_process(reason="COMM_SELF models: a serial sweep")
def test_a_sweep_point_no_solver_certifies_is_certified_from_where_the_probe_settles():
    """demo_phase's alpha = 1 panel at (Gamma, V0) = (0.1374, 1.863): continuation and
    PTC miss the state (the uniform mesh's balances fail by 30-50 %); the probe's time
    loop settles at T = 648 on its focused mesh and Newton certifies it there, every
    check passed (63 such points in the panel: 7 left uncertified, was 63)."""
    from mpi4py import MPI

    from dolfinx_halo.geometry import get_geometry
    from dolfinx_halo.model import Model
    from dolfinx_halo.studies.sweep import solve_point

    p = Parameters(alpha=1.0, M=0.0, B=0.0, nu=1.0, Gamma=0.1374, V0=1.863)
    model = Model(get_geometry("sphere").meshed("uniform"), p, 40, comm=MPI.COMM_SELF)
    case = Case(geometry="sphere", mesh="uniform", cells=40, steady=True, params=p, stability=False)
    plain = solve_point(replace(case, diagnose=False), model, p, finer={})
    assert not plain.steady
    probed = solve_point(case, model, p, finer={})
    assert probed.steady and probed.diagnosis == "settles" and probed.location == "centre", probed.how
    assert "settles" in probed.why and not probed.failed_checks


@pytest.mark.one_process(reason="a COMM_SELF run of one case")
def test_a_fixed_step_run_whose_probe_needs_a_tighter_rtol_is_told_its_step_is_too_large():
    """Stress case 7 (`stress --points 100 --seed 5`): dT = 1.38 on the cylinder does
    not resolve the transient; the probe at rtol 1e-3 reached T with a summed error
    above 2 % (was: 'solver failure'); at the rtol its bound asks it says the step is
    too large, with the steps it took."""
    from mpi4py import MPI

    p = Parameters(alpha=1.0708949613728647, Gamma=5.965362341824467, V0=1.2515000903233784, M=7.530250511753844,
                   B=3.9926167290305274, nu=1.0, e_b=0.05971753929900371)
    case = Case(geometry="cylinder", params=p, cells=40, dt=1.379664826323121, T=9.490912269932116,
                output_interval=9.490912269932116)
    result = run(case, comm=MPI.COMM_SELF, log=lambda *a, **k: None)
    d = result.summary["diagnosis"]
    assert result.status == "unresolved" and d["kind"] == "step_too_large", d
    assert d["probe_rtol"] < 1e-3 and d["dt_range"][1] < 1.38


@pytest.mark.one_process(reason="numpy only: the probe's time loop replaced by blow-ups of known times")
def test_a_collapse_is_confirmed_on_the_first_two_neighbouring_meshes_that_agree(monkeypatch):
    """The ladder n, 2n, 4n: blow-up times 3.951, 3.775, 3.784 (stress seed 5 case 42,
    measured on 160, 320, 640 focused cells) agree within 2 % only from 2n to 4n, so
    the collapse is confirmed there; 2.305, 7.854, 4.478 (case 88) never agree: a
    solver failure naming every level."""
    from dolfinx_halo.driver import probe

    def ladder(times):
        def fake(geometry, params, cells, comm, T=None, steps=None, rtol=None):
            t_star = times[cells]
            t = np.linspace(0.0, 0.9999 * t_star, 600)
            n = len(t)
            h = np.column_stack([t, np.full(n, 1e-3), (1.0 - t / t_star) ** -1.5, np.zeros(n), np.zeros(n),
                                 np.ones(n), np.ones(n)])
            return None, h, None
        return fake

    monkeypatch.setattr(probe, "run_probe", ladder({160: 3.951, 320: 3.775, 640: 3.784}))
    kind, ev = probe.classify(probe.run_probe(None, None, 160, None)[1])
    d = probe._confirmed(None, None, 160, None, None, kind, ev)
    assert d["kind"] == "collapse" and d["confirmed_cells"] == 640 and d["coarse"]["cells"] == 320, d
    assert abs(d["blow_up_time"] - 3.784) < 0.01 and "640 cells" in probe.diagnosis_in_words(d)
    monkeypatch.setattr(probe, "run_probe", ladder({160: 2.305, 320: 7.854, 640: 4.478}))
    kind, ev = probe.classify(probe.run_probe(None, None, 160, None)[1])
    d = probe._confirmed(None, None, 160, None, None, kind, ev)
    assert d["kind"] == "solver_failure" and [c for c, _, _ in d["ladder"]] == [160, 320, 640], d
    assert "within 2 %" in d["reason"] and "640 cells: collapse" in d["reason"]


@pytest.mark.one_process(reason="validation only")
def test_a_courant_step_run_on_the_focused_mesh_is_refused():
    """Its first cell is 1e-6: a Courant-limited run to T = 1 took 539124 steps."""
    with pytest.raises(ValueError, match="--rtol"):
        Case(geometry="sphere", mesh="focused", cells=40, T=1.0).validate()
    Case(geometry="sphere", mesh="focused", cells=40, T=1.0, rtol=1e-3).validate()
