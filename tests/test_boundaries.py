"""Phase boundaries traced as curves: the arclength tracer on known curves,
the exact alpha = 0 rule, every alpha = 0.1 point confirmed by Newton solves from the
uniform state across it, and the curves converged in the cells."""

import csv
import os

import numpy as np
import pytest
from mpi4py import MPI

from dolfinx_halo.cli import main
from dolfinx_halo.geometry import get_geometry
from dolfinx_halo.parameters import Parameters
from dolfinx_halo.studies import arclength
from dolfinx_halo.studies.boundaries import CONFIRM, Solver, run_boundaries

QUIET = dict(log=lambda *a: None)


@pytest.mark.one_process(reason="numpy only")
def test_the_tracer_closes_a_circle_and_crosses_a_box():
    circle = arclength.trace(lambda x: x @ x - 1.0, np.array([1.0, 0.0]), np.array([0.0, 1.0]),
                             ((-2, 2), (-2, 2)), 0.1, 1e-4, 0.4)
    radii = np.linalg.norm(np.array(circle.points), axis=1)
    assert circle.ends == ["closed"] and np.max(abs(radii - 1)) < 1e-7 and len(circle.points) < 60
    line = arclength.trace(lambda x: x[1] - 0.5 * x[0] - 0.1, np.array([0.0, 0.1]), np.array([1.0, 0.5]),
                           ((-1, 1), (-1, 1)), 0.1, 1e-4, 0.4)
    p = np.array(line.points)
    assert line.ends == ["edge", "edge"] and np.allclose(p[:, 1], 0.5 * p[:, 0] + 0.1, atol=1e-8)
    assert np.isclose(p[:, 0].min(), -1.0) and np.isclose(p[:, 0].max(), 1.0)


#: under mpirun the tracer's work is dealt to the ranks alike for every case: the strip's run at alpha = 0
#: and the sphere's at alpha = 0.1 tell it
_DEALT_ALIKE = pytest.mark.one_process(reason="dealt to the ranks as the strip's and alpha = 0.1's are")


@pytest.mark.slow
@pytest.mark.parametrize("geometry,d", [("strip", 1), pytest.param("cylinder", 2, marks=_DEALT_ALIKE),
                                        pytest.param("sphere", 3, marks=_DEALT_ALIKE)])
def test_alpha0_the_traced_boundary_is_d_V0_equal_Gamma(geometry, d, tmp_path):
    base = Parameters(alpha=0.0, M=0.0, B=0.0, nu=1.0)
    out = str(tmp_path) if MPI.COMM_WORLD.size == 1 else os.path.join("/tmp", f"bnd_test_{geometry}")
    # V = -V0 R lies in the P2 space: the centre's test function is exact on any mesh, 50 cells will do
    summary, rows = run_boundaries(get_geometry(geometry).meshed("graded"), 50, base, out, **QUIET)
    G, V = np.array([r["Gamma"] for r in rows]), np.array([r["V0"] for r in rows])
    # exact to the corrector's tolerance (1e-8 in ln Gamma, ln V0): 3.2e-9 measured on 1 and 2 ranks
    assert len(rows) >= 10 and np.max(abs(d * V / G - 1)) < 2e-8
    assert G.min() <= 0.1 * (1 + 1e-6) and G.max() >= 10 * (1 - 1e-6)  # over Gamma in [0.1, 10]
    assert {r["boundary"] for r in rows} == {"centre/edge"} and not summary["unconfirmed"]


@pytest.mark.slow
@pytest.mark.parametrize("alpha", [0.1, pytest.param(1.0, marks=_DEALT_ALIKE)])
def test_every_point_confirmed_across_the_curve_and_converged(alpha, tmp_path):
    """alpha 0.1 and 1: every point written is confirmed, a sample again by fresh solvers;
    alpha 0.1: the curves move by less than 5e-6 from 200 to 400 cells (measured 8.0e-7 on 1 and
    2 ranks; alpha 1: 3.4e-5, README)."""
    base = Parameters(alpha=alpha, M=0.0, B=0.0, nu=1.0)
    geometry = get_geometry("sphere").meshed("graded")
    out = str(tmp_path) if MPI.COMM_WORLD.size == 1 else f"/tmp/bnd_test_alpha{alpha:g}"
    summary, rows = run_boundaries(geometry, 200, base, out, finer=400 if alpha == 0.1 else None, **QUIET)
    assert {r["boundary"] for r in rows} == {"centre/shell", "edge/shell"} and all(r["confirmed"] for r in rows)
    if alpha == 0.1:
        assert summary["convergence"]["max_shift"] < 5e-6 and summary["convergence"]["not_located"] == 0
    # a sample confirmed again by fresh Solvers (none of the tracer's states): Newton continued
    # from their own state at the default parameters, for V0 < 5 (continued from it, Newton fails
    # at V0 ~ 10: the tracer reaches there along the curve)
    sample = [r for r in rows if r["V0"] < 5][1::6]
    assert len(sample) >= 4
    for row in sample:
        x = np.log([row["Gamma"], row["V0"]])
        n = np.array([row["normal_Gamma"], row["normal_V0"]])
        sides = []
        for s in (-1.0, 1.0):
            fresh = Solver(geometry, 200, base)
            assert fresh.facts(np.log([2.5, 1.0])) is not None
            sides.append(fresh.facts(x + s * CONFIRM * n))
        assert None not in sides and sides[0]["class"] != sides[1]["class"], (row, sides)
        assert {sides[0]["class"], sides[1]["class"]} == set(row["boundary"].split("/"))
    if MPI.COMM_WORLD.rank == 0:
        with open(os.path.join(out, "boundaries.csv")) as f:
            assert len(list(csv.DictReader(f))) == len(rows)
        assert os.path.getsize(os.path.join(out, "boundaries.png")) > 10_000


@pytest.mark.serial
def test_the_command_refuses_an_empty_box(capsys, tmp_path):
    assert main(["boundaries", "--Gamma-range", "2", "1", "--out", str(tmp_path / "b")]) == 2
    assert "--Gamma-range 2 1" in capsys.readouterr().err


class _Synthetic(Solver):
    """A Solver whose states are a formula: the growth rate Gamma - 2 (a Hopf line at
    Gamma = 2) at both resolutions, a shell everywhere."""

    def __init__(self):
        self.solves = 0

    def facts(self, x, stability=False):
        self.solves += 1
        rate = float(np.exp(x[0]) - 2.0)
        return {"Gamma": float(np.exp(x[0])), "V0": float(np.exp(x[1])), "centre": 1.0, "edge": -1.0,
                "class": "shell", "peak_A": 1.0, "peak_r": 0.5, "kappa": 1.0, "growth": rate,
                "growth_coarse": rate, "oscillatory": True, "cells": 0}

    def seed(self, states=()):
        self.seeds = list(states)  # a formula has no states to start from

    def state_columns(self):
        return {}


@pytest.mark.one_process(reason="a formula for a solver")
def test_a_growth_rate_zero_is_traced_and_confirmed_as_a_stability_boundary():
    from dolfinx_halo.studies.boundaries import BOX, brackets, coarse_map, trace_boundary

    solver = _Synthetic()
    grid, lg, lv = coarse_map(solver, BOX, 8)
    found = brackets(grid, lg, lv, "growth")
    assert found and not brackets(grid, lg, lv, "centre")
    traced = trace_boundary(solver, "growth", found[0], BOX)
    G = np.array([r["Gamma"] for r in traced["rows"]])
    assert traced["ends"] == ["edge", "edge"] and np.allclose(G, 2.0, rtol=1e-8)
    assert all(r["confirmed"] and r["boundary"] == "stable/unstable (oscillatory)" for r in traced["rows"])


@pytest.mark.one_process(reason="numpy only")
def test_a_growth_rate_the_two_meshes_disagree_on_is_no_evidence():
    from dolfinx_halo.studies.boundaries import side_class

    facts = {"growth": 28.6, "growth_coarse": 0.61, "oscillatory": False, "class": "shell"}
    assert side_class(facts, "growth") == "stability unsettled" and side_class(facts, "edge") == "shell"
    assert side_class({**facts, "growth_coarse": 27.0}, "growth") == "unstable"


@pytest.mark.slow
@pytest.mark.serial
def test_the_command_reports_how_far_its_points_move(tmp_path):
    """By default every point is located again on twice the cells: summary.json's
    'convergence' and boundaries.csv's 'shift' (alpha = 0: the boundary is exact, the shifts are
    the corrector's tolerance 1e-8: 2.3e-9 measured)."""
    import json

    out = tmp_path / "b"
    assert main(["boundaries", "--alpha", "0", "--geometry", "strip", "--cells", "50", "--grid", "4", "-q",
                 "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["convergence"]["cells"] == 100 and summary["convergence"]["max_shift"] < 2e-8
    with open(out / "boundaries.csv") as f:
        shifts = [float(r["shift"]) for r in csv.DictReader(f)]
    assert shifts and max(shifts) < 2e-8


@pytest.mark.compares_ranks
def test_the_coarse_map_is_the_same_on_one_rank_as_on_all():
    """Each row of the map is a job of the scheduler (the next row to the rank that comes free):
    the facts are the steady states', whichever rank found them after whatever it solved before."""
    from dolfinx_halo.studies.boundaries import BOX, coarse_map

    base = Parameters(alpha=0.1)
    every = coarse_map(Solver(get_geometry("sphere"), 40, base), BOX, 3, MPI.COMM_WORLD)[0]
    alone = coarse_map(Solver(get_geometry("sphere"), 40, base), BOX, 3)[0]
    assert sorted(every) == sorted(alone) and len(alone) == 9
    for key, f in alone.items():
        g = every[key]
        assert (f is None) == (g is None), key
        if f is not None:
            assert f["class"] == g["class"] and np.isclose(f["peak_A"], g["peak_A"], rtol=1e-6), key


@pytest.mark.one_process(reason="one rank's Solver on MPI.COMM_SELF")
def test_a_job_starts_from_its_seed_not_from_what_its_rank_solved_before():
    """Under mpirun the scheduler deals jobs as the ranks finish: a job's answer must not depend
    on the states its rank found in earlier jobs (a far start once made a point on 400 cells
    not located, CI stop 45). Seeded alike, a used Solver and a fresh one answer alike."""
    base = Parameters(alpha=0.1, M=0.0, B=0.0, nu=1.0)
    geometry = get_geometry("sphere").meshed("graded")
    first = Solver(geometry, 40, base)
    x0, x1, far = np.log([2.0, 0.7]), np.log([2.1, 0.72]), np.log([0.3, 0.1])
    assert first.facts(x0) is not None
    seed = (x0, first.state_columns())
    used, fresh = Solver(geometry, 40, base), Solver(geometry, 40, base)
    assert used.facts(far) is not None and used.facts(x1 + 0.05) is not None
    used.seed([seed])
    fresh.seed([seed])
    assert len(used.found[0]) == len(fresh.found[0]) == 1
    a, b = used.facts(x1), fresh.facts(x1)
    assert a is not None and b is not None
    for key in ("centre", "edge", "peak_A", "kappa"):
        assert np.isclose(a[key], b[key], rtol=1e-10, atol=1e-12), (key, a[key], b[key])
