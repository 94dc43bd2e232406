"""The stress suite (dolfinx_halo.stress): its quick run has no silent
failure, and its judge is not blind."""

import json
import os

import numpy as np
import pytest
from mpi4py import MPI

from conftest import run_main

from dolfinx_halo.io.files import write_csv, write_json
from dolfinx_halo.studies.judge import judge_folder as judge
from dolfinx_halo.studies.stress import in_paper_box, run_stress


@pytest.mark.slow
@pytest.mark.one_process(reason="each case runs on COMM_SELF: 2 ranks share out the same 40 runs")
def test_quick_stress_has_no_silent_failures(tmp_out):
    """No answer the code certifies is rejected by the judge (seed 0 had one
    fixed-step run 'completed' while off in peak A against dT / 4 before the
    time_error check; it is now 'unresolved')."""
    summary = run_stress(os.path.join(tmp_out, "stress"), quick=True, seed=0, log=lambda *a: None)
    assert summary["points"] == 40
    assert sum(summary["counts"].values()) == 40
    assert summary["silent_failures"] == 0, summary["silent"]
    assert summary["counts"]["steady"] + summary["counts"]["completed"] >= 10  # it does judge answers (13 of 40)
    # every run without an answer carries a diagnosis; no plain steady state goes below -2 % of its peak
    assert summary["undiagnosed"] == 0 and summary["negative_steady"] == 0, summary
    assert summary["diagnoses"]["settles"] == 0  # a probe that settles gives the answer, or says why not
    box = summary["paper_box"]  # the paper's own box, counted apart
    assert sum(box["counts"].values()) == box["points"]  # (with B <= 1 none of seed 0's 40: a count of 0 is one)
    if MPI.COMM_WORLD.rank == 0:  # rank 0 writes the table
        assert box["points"] == sum(in_paper_box(r) for r in _rows(tmp_out))
    if MPI.COMM_WORLD.rank == 0:
        assert os.path.exists(os.path.join(tmp_out, "stress", "stress.csv"))


def _rows(tmp_out):
    import csv

    with open(os.path.join(tmp_out, "stress", "stress.csv")) as f:
        return list(csv.DictReader(f))


@pytest.mark.one_process(reason="rank 0 judges files alone")
def test_the_judge_rejects_planted_failures(tmp_path):
    """A 'steady' sphere state whose files break positivity, or the balance of
    A, is rejected by the judge; the exact alpha = 0 profile is accepted."""
    if MPI.COMM_WORLD.rank != 0:
        return
    r = np.linspace(0, 1, 201)
    G, V0 = 5.0, 0.5  # alpha = 0: A = R^(Gamma/V0 - 3), e: linear law, e_b = 1
    A = r ** (G / V0 - 3)
    params = {"alpha": 0.0, "Gamma": G, "V0": V0, "M": 0.0, "B": 0.0, "nu": 1.0, "eta": 1.0, "eta_prime": -1.0,
              "e_b": 1.0, "relaxation": "linear"}
    # e from its exact balance: mean (1 - e) = -3 V0 e_b; a constant e = 1 + 3 V0 is enough for the judge
    e = np.full_like(r, 1 + 3 * V0)

    def folder(name, A_values, **changed):
        path = tmp_path / name
        path.mkdir()
        write_csv(str(path / "profile.csv"), {"r": r, "A": A_values, "e": e, "V": -V0 * r}, MPI.COMM_SELF)
        write_json(str(path / "summary.json"), {"status": "steady", "params": {**params, **changed},
                                                 "geometry": "sphere", "dimension": 3, "cells": 200, "case": {}},
                   MPI.COMM_SELF)
        return str(path)

    assert judge(folder("exact", A))[0] == "ok"
    bad = A.copy()
    bad[100] = -0.5
    verdict, reason = judge(folder("negative", bad))
    assert verdict == "bad" and "positivity" in reason
    # alpha = 0 has an exact answer: a profile 1 % off it at r >= 1e-3 is rejected ...
    verdict, reason = judge(folder("off_exact", A * (1 + 0.01 * r)))
    assert verdict == "bad" and "exact solution" in reason
    # ... and with alpha > 0 (no exact answer) the balance of A still catches a wrong mass
    verdict, reason = judge(folder("mass", 1.5 * A, alpha=0.1))
    assert verdict == "bad" and "balance of A" in reason


@pytest.mark.one_process(reason="rank 0 judges files alone")
def test_the_judge_times_a_fixed_step_run_against_bdf2(tmp_path):
    """Paper-box case 16 (a strip, 7 fixed steps of 1.59 to T = 11.4): its peak
    of A, 2.3604, is within 0.2 % of BDF2 at rtol 1e-4 (2.3633), so the judge
    accepts it (its old dT / 4 reference stopped at the step guard and called it
    a silent failure); the same folder with the peak 10 % off is rejected."""
    if MPI.COMM_WORLD.rank != 0:
        return
    status, _, err = run_main(
        "solve", "--geometry", "strip", "--cells", "40", "--T", "11.373973358189993", "--dt", "1.587710742419931",
        "--alpha=0.29500644280551946", "--Gamma=3.4478115470135697", "--V0=1.1252759741720897",
        "--M=1.4904802337071255", "--B=4.824838719898679", "--nu=1.4", "--e-b=0.4041521519196493",
        "--relaxation", "quadratic", "--out", tmp_path / "c16")
    assert status == 0, err
    assert judge(str(tmp_path / "c16")) == ("ok", "")
    path = tmp_path / "c16" / "summary.json"
    s = json.loads(path.read_text())
    s["peak_A"] *= 1.1
    path.write_text(json.dumps(s))
    verdict, reason = judge(str(tmp_path / "c16"))
    assert verdict == "bad" and "time step" in reason, reason


@pytest.mark.serial
@pytest.mark.parametrize("args, words", [
    (["--points", "0"], "--points: must be a positive integer"),
    (["--seed", "-1"], "--seed: must be a non-negative integer"),
    (["--out", "/proc/no/such/folder"], "cannot use /proc/no/such/folder"),
])
def test_stress_bad_input_is_one_line_and_exit_2(tmp_path, args, words):
    status, _, err = run_main("stress", "--quick", "--out", tmp_path / "s", *args)
    assert status == 2 and words in err and "Traceback" not in err, err


@pytest.mark.one_process(reason="numpy only")
def test_the_judge_integrates_a_nonlinear_law_of_a_p1_field():
    """The mean of law(u) for P1 u on triangles: the vertex rule is exact for u only
    (two triangles, u = x, law u^2: vertex rule 1/2, exact 1/3)."""
    from dolfinx_halo.geometry import get_geometry
    from dolfinx_halo.studies.judge import domain_mean

    x = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]])
    cells = np.array([[0, 1, 2], [0, 2, 3]])
    u = x[:, 0]
    square = get_geometry("square")
    assert np.isclose(domain_mean(square, x, cells, u), 0.5, rtol=1e-12)  # P1 itself: exact
    assert abs(domain_mean(square, x, cells, u, lambda v: v ** 2) - 1 / 3) < 3e-3
