"""The qualitative verdicts of REPRODUCTION.md, at a coarse resolution.

Each test states a verdict measured at full resolution by a scene and checks
that it still holds on a coarse mesh: where it agrees with the paper and
where it differs (then the test pins what the model does, so a change shows).
"""

import dataclasses
import json
import os

import numpy as np
import pytest
from mpi4py import MPI

from dolfinx_halo.case import Case
from dolfinx_halo import exact
from dolfinx_halo.geometry import get_geometry
from dolfinx_halo.parameters import Parameters
from dolfinx_halo.scenes import available, run_scene
from dolfinx_halo.studies.sweep import classify, sweep

SPHERE = get_geometry("sphere")


def steady(points, cells=40, **options):
    case = Case(geometry="sphere", mesh=SPHERE.mesh_kind, cells=cells, steady=True, params=points[0], diagnose=False)
    results = sweep(dataclasses.replace(case, **options), points)
    for r in results:
        assert r.steady, f"not certified: {r}"
    return results


@pytest.mark.one_process(reason="numpy only")
def test_classify():
    r = np.linspace(0, 1, 11)
    assert classify(r, 1 - r) == "centre"
    assert classify(r, r) == "edge"
    assert classify(r, 1 + np.sin(np.pi * r)) == "shell"
    assert classify(r, np.ones_like(r)) == "edge"  # flat: no interior maximum


def test_alpha0_phase_boundary_is_V0_equal_Gamma_over_3():
    """Fig. 3A: the maximum is at the centre iff V0 > Gamma/3 (the exact
    solution), not 'V0 > 3 Gamma' as the paper writes: V0 = Gamma is between."""
    G = 1.5
    points = [Parameters(alpha=0.0, Gamma=G, V0=V) for V in (0.3, 0.6, 1.5)]
    locations = [r.location for r in steady(points)]
    assert locations == ["edge", "centre", "centre"]
    assert [exact.location_alpha0(G, p.V0) for p in points] == locations


def test_halo_needs_elasticity_and_Gamma_above_one():
    """Fig. 3B: alpha = 0.1, V0 = 1: a shell at Gamma = 2.5 (vi) and 1 (vii),
    the centre at Gamma = 0.4 (viii), the edge once V0 < Gamma/3 (Gamma = 10);
    at alpha = 0 the same (Gamma, V0) = (2.5, 1) has no halo."""
    points = [Parameters(alpha=0.1, Gamma=G, V0=1.0) for G in (2.5, 1.0, 0.4, 10.0)]
    points.append(Parameters(alpha=0.0, Gamma=2.5, V0=1.0))
    assert [r.location for r in steady(points)] == ["shell", "shell", "centre", "edge", "centre"]


def test_drugs_from_point_iii():
    """demo_drugs: from (iii) = (Gamma, V0) = (2.5, 2.5), cytochalasin (V0 x 0.6)
    moves the peak inward; phalloidin (Gamma x 0.3) collapses it to the centre."""
    base = Parameters(alpha=0.1, Gamma=2.5, V0=2.5)
    iii, cyto, phal = steady([base, Parameters(alpha=0.1, Gamma=2.5, V0=1.5),
                              Parameters(alpha=0.1, Gamma=0.75, V0=2.5)], cells=60)
    assert iii.location == cyto.location == "shell"
    assert cyto.peak_r < iii.peak_r - 0.05
    assert phal.location == "centre"


def test_modulus_independent_of_density_still_gives_a_halo():
    """Differs from the supplement: nu = 0 (G constant) keeps an interior
    maximum at the halo parameters; the peak sits further in than for nu = 1."""
    nu0, nu1 = steady([Parameters(nu=0.0), Parameters(nu=1.0)], cells=60)
    assert nu0.location == nu1.location == "shell"
    assert nu0.peak_r < nu1.peak_r


def test_bulk_assembly_flattens_the_profile():
    """Fig. 5B at Fig. 2B's parameters: (max A - min A) / mean A falls with B."""
    base = dict(alpha=0.01, Gamma=10.0, V0=1.5, M=1.0)
    variation = []
    for r in steady([Parameters(**base, B=B) for B in (0.0, 1.0, 5.0)], cells=60):
        assert r.location == "edge"
        mean = exact.mean_density(10.0, 1.5, r.params["B"])
        variation.append((r.peak_A - r.centre_A) / mean)
    assert variation[0] > variation[1] > variation[2]


def test_total_stress_is_constant_and_switches_at_the_peak(tmp_out):
    """Fig. 4 (vi): the total stress is constant to discretisation error (R > 0.05),
    and the elastic/viscous switch sits within 0.1 of the peak of A."""
    from dolfinx_halo.io.files import read_csv

    module = available()["demo_stress"]
    out = os.path.join(tmp_out, "stress")
    verdict = run_scene("demo_stress", out, quick=True, log=lambda *a: None)
    vi = verdict["vi_Gamma2.5"]
    assert vi["location"] == "shell"
    for v in verdict.values():
        assert v["steady"] and v["total_spread_relative"] < 1e-2
    assert abs(vi["switch_r"] - vi["peak_r"]) < 0.1
    if MPI.COMM_WORLD.rank == 0:  # the verdict is the scene's measure of the profile it wrote
        facts = module.stress_facts(read_csv(os.path.join(out, "vi_Gamma2.5", "profile.csv")))
        assert np.isclose(facts["total_spread_relative"], vi["total_spread_relative"], rtol=1e-6)


@pytest.mark.slow
@pytest.mark.one_process(reason="a radial family on all ranks, as test_scenes_radial's (6x the serial wall)")
def test_myosin_scene_reports_every_variant(tmp_out):
    """Fig. 5A (demo_myosin --quick, 60 cells): M = 0, 1, 2 are linearly
    stable steady halos (Newton) with inward flow that speeds up with M. M = 5 (a
    sharp ridge near the edge) was 'unresolved' at 60 cells (grid-scale extrema, no
    state at 480); the uniform start, marched along its characteristics to its step budget, and
    Newton from where it got to certifies the state (before the march: from the probe's settled time
    loop), refined to 3840 graded cells: a shell with the exact means
    (d V0 + B) / Gamma = 1.2 and 1 + d V0 e_b = 4 (measured 1.2000002, 4.0000008); its
    growth rates on the uniform mesh are not found (stable is None, said in the
    summary). M = 10 has no certified answer (from the march's profile a state with grid-scale
    extrema at the cap of 3840 cells: unresolved)."""
    verdict = run_scene("demo_myosin", os.path.join(tmp_out, "myosin"), quick=True, log=lambda *a: None)
    v = verdict["variants"]
    for M in (0, 1, 2):
        assert v[f"M{M}"]["steady"] and v[f"M{M}"]["stable"] is True, v[f"M{M}"]
        assert v[f"M{M}"]["max_outward_V"] < 1e-6
    assert v["M0"]["mean_speed"] < v["M1"]["mean_speed"] < v["M2"]["mean_speed"]
    m5, m10 = v["M5"], v["M10"]
    assert m5["steady"] and m5["status"] == "steady" and m5["location"] == "shell" and m5["stable"] is None, m5
    with open(os.path.join(tmp_out, "myosin", "M5", "summary.json")) as f:
        s5 = json.load(f)
    # Newton went on from where the march got to (T = 68, at its step budget: 6813 cells held, the ridge's
    # cells not merged), so whether the start reaches it is undecided, and said
    assert s5["found_by_march"] is True and s5["reached_from_start"] is None and "budget" in s5["from_start_reason"]
    assert all(c["ok"] for c in s5["checks"].values())
    assert abs(s5["mean_A"] / 1.2 - 1) < 1e-5 and abs(s5["mean_e"] / 4.0 - 1) < 1e-5
    assert s5["stability"]["computed"] is False and s5["stability"]["reason"]
    # M = 10: Newton from where the march got to (T = 13.9) finds a state, but with grid-scale extrema
    # still at the refinement's cap of 3840 cells: unresolved (before the march: not_steady)
    assert not m10["steady"] and m10["status"] == "unresolved" and "3840" in m10["reason"], m10


@pytest.mark.one_process(reason="COMM_SELF models only")
def test_myosin_10_transient_is_stopped_by_the_step_guard():
    """Fig. 5A, coarse and short: at M = 1 (halo parameters) the run completes
    with inward flow. At M = 10 the density concentrates without bound within
    T ~ 1 at 60 cells and any step (A ~ 1e5 with A < 0 next to it): the old
    'outward flow inside the shell' of this test was read off such states.
    The step guard stops the run as 'unresolved' (positivity) and says so."""
    from dolfinx_halo.model import Model
    from dolfinx_halo.driver import run_strategy
    from dolfinx_halo.model.timestep import step_size

    model = Model(SPHERE, Parameters(M=1.0), 60, comm=MPI.COMM_SELF)
    result = run_strategy(model, "transient", dt=step_size(model, 1.0), T=10.0)
    assert result.status == "completed", result.message
    assert model.V.x.array.max() < 1e-8
    model = Model(SPHERE, Parameters(M=10.0), 60, comm=MPI.COMM_SELF)
    result = run_strategy(model, "transient", dt=step_size(model, 1.0), T=30.0)
    assert result.status == "unresolved" and "positivity" in result.failed_checks, result.message
    assert result.t_end < 5.0


@pytest.mark.slow
def test_phase_scene_writes_panels(tmp_out):
    """demo_phase's machinery on a 2 x 2 grid per alpha: files, counts and the
    alpha = 0 agreement with the exact rule."""
    import json

    from dolfinx_halo.studies.phase import run_phase

    module = available()["demo_phase"]
    out = os.path.join(tmp_out, "phase")
    case = dataclasses.replace(module.SCENE, cells=30)
    summary = run_phase(case, out, (0.0, 0.1), [0.5, 5.0], [0.3, 2.0], points=module.POINTS[:3],
                        log=lambda *a: None, max_steps=2000, boundary_cells=40)
    traced = summary["boundaries"]["0"]  # the alpha = 0 curve V0 = Gamma / 3 crosses the box
    assert traced["points"] >= 3 and [c["boundaries"] for c in traced["curves"]][0] == ["centre/edge"]
    assert traced["convergence"]["cells"] == 80 and traced["convergence"]["max_shift"] < 1e-6  # alpha 0: exact
    # Gamma 0.5, V0 2: A ~ R^-2.75 at the centre, over- and undershooting at the first 5 nodes at
    # every resolution (inside the 7-cell core of dolfinx_halo.driver.checks): certified, and right
    panel = summary["panels"]["0"]
    assert panel["agree_with_exact"] == panel["certified"] == 4 and panel["unresolved"] == 0
    if MPI.COMM_WORLD.rank == 0:
        assert os.path.getsize(os.path.join(out, "phase.png")) > 10_000
        assert os.path.exists(os.path.join(out, "boundaries_alpha_0.1", "boundaries.csv"))
        with open(os.path.join(out, "summary.json")) as f:
            assert json.load(f)["marked_points"]["iii"]["location"] == "shell"
