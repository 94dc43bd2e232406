"""Singular centres: the graded radial mesh resolves A ~ r^p, the
summary says the centre is singular and never shows a node value there, and the
probe tells a collapse, an oscillation and a settling run apart."""

import numpy as np
import pytest
from mpi4py import MPI

from dolfinx_halo import Case, Parameters, exact, run
from dolfinx_halo.driver import probe

QUIET = dict(log=lambda *a: None)


@pytest.mark.parametrize("geometry,d", [("strip", 1), ("cylinder", 2), ("sphere", 3)])
@pytest.mark.parametrize("ratio", [1.1, 30.0])
def test_default_settings_resolve_the_alpha0_singular_centre(geometry, d, ratio):
    """d V0 / Gamma from 1.1 to 30: within 1e-3 of the exact A for r >= 1e-3 (measured 6e-6 to
    6.8e-4), the exponent fitted as predicted (to 5e-6 to 1.5e-4 of 1 + |p|, on 1 and 2 ranks),
    the peak a resolved value, no value at R = 0."""
    Gamma = 1.0
    p = Parameters(alpha=0.0, M=0.0, B=0.0, Gamma=Gamma, V0=ratio * Gamma / d, nu=1.0)
    result = run(Case(geometry=geometry, cells=80, steady=True, params=p, stability=False), **QUIET)
    assert result.status == "steady", result.message
    s = result.summary
    predicted = Gamma / p.V0 - d
    sc = s["singular_centre"]
    assert sc is not None and abs(sc["A_exponent"] - predicted) < 1e-3 * (1 + abs(predicted)), sc
    assert sc["resolved_to"] < 1e-3 and s["centre_A"] is None
    if MPI.COMM_WORLD.rank == 0:
        r, A = result.profile["r"], result.profile["A"]
        far = r >= 1e-3
        want = exact.density_alpha0(r[far], p.Gamma, p.V0, p.B, d)
        assert np.max(np.abs(A[far] / want - 1)) < 1e-3
        assert s["peak_r"] >= sc["resolved_to"] and np.isclose(s["peak_A"], A[r >= sc["resolved_to"]].max())
        assert np.array_equal(result.profile["core"] == 1, r < sc["resolved_to"])


def test_a_regular_centre_is_not_called_singular():
    p = Parameters(alpha=0.0, M=0.0, B=0.0, Gamma=2.0, V0=0.2, nu=1.0)  # exponent 10 - 3 = 7
    s = run(Case(geometry="sphere", cells=80, steady=True, params=p, stability=False), **QUIET).summary
    assert s["singular_centre"] is None and not s["centre"]["singular"] and s["centre_A"] is not None


def _history(t, top, rates):
    n = len(t)
    return np.column_stack([t, np.full(n, 1e-3), top, np.zeros(n), np.zeros(n), rates, rates])


@pytest.mark.one_process(reason="numpy only")
def test_the_probe_classifies_a_blow_up_with_its_time_and_exponent():
    t = np.linspace(0.0, 0.999, 400)
    h = _history(t, (1.0 - t) ** -1.5, np.ones_like(t))  # T* = 1, A ~ (T* - T)^-1.5
    kind, ev = probe.classify(h)
    # measured: T* 1.2e-4 and the exponent 3.9e-3 off
    assert kind == "collapse" and abs(ev["blow_up_time"] - 1.0) < 1e-3 and abs(ev["exponent"] - 1.5) < 0.02


@pytest.mark.one_process(reason="numpy only")
def test_the_probe_classifies_an_oscillation_and_a_settling_run():
    t = np.linspace(0.0, 40.0, 4000)
    kind, ev = probe.classify(_history(t, 2.0 + 0.3 * np.sin(2 * np.pi * t / 3.0), np.ones_like(t)))
    assert kind == "oscillation" and abs(ev["period"] - 3.0) < 5e-3  # measured 7.5e-4
    kind, _ = probe.classify(_history(t, 2.0 + np.exp(-t), np.exp(-t)))  # rates 4e-18 at the end
    assert kind == "settles"
    kind, _ = probe.classify(_history(t, 2.0 + 0.3 * np.exp(-t) * np.sin(t), np.full_like(t, 1e-3)))
    assert kind is None  # a damped wobble that has not settled: none of the three


def test_a_steady_search_that_fails_is_rescued_by_the_probe():
    """Newton (deepening, PTC) and refinement miss this state (case 62 of `stress
    --points 100 --seed 5`; the quick stress run's case 9, used here before, is now
    found by Newton on the mesh graded toward R = 1); the probe's time loop reaches
    it, Newton certifies it there and the refinement resolves it: the run says how
    it was found. With the march of the start (from_start, the default) the march settles
    first (since its settling test counts parcels at rest) and Newton from its profile finds
    the state: found_by_march, reached from the start; the probe's road is the one of a
    case with from_start off (a study's point)."""
    p = Parameters(alpha=7.633000479120275, Gamma=4.2568333149824245, V0=0.05901143810867189, M=16.596525269312984,
                   B=2.7357154667907784, nu=1.4, e_b=19.09428876310886, relaxation="quadratic")
    result = run(Case(geometry="sphere", cells=40, steady=True, params=p, max_steps=2000, from_start=False), **QUIET)
    assert result.status == "steady", result.message
    found = result.summary["found_by_probe"]
    assert found["kind"] == "settles" and found["probe_cells"] == 160, found
    assert not result.summary.get("diagnosis")
    marched = run(Case(geometry="sphere", cells=40, steady=True, params=p, max_steps=2000), **QUIET)
    assert marched.status == "steady" and marched.summary["found_by_march"], marched.message
    assert marched.summary["reached_from_start"] is True
    assert np.isclose(marched.summary["peak_A"], result.summary["peak_A"], rtol=1e-3)
