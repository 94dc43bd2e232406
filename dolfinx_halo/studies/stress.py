"""The stability stress suite: ``python -m dolfinx_halo stress``.

Random cases from the box the CLI documents (alpha 0-10, Gamma 0.05-50, V0
0.01-20, M 0-20, B 0-5, nu in {0, 1, 7/5, 11/5, 5/2}, both relaxation laws,
e_b 0.01-100; log-uniform where the range spans decades), or (``--box paper``)
the paper's own (alpha 0-1, M 0-10, Gamma and V0 0.1-10, B 0-1), three kinds:

* ``steady``  a radial steady state (strip, cylinder or sphere; Newton, the default
              refinement);
* ``fixed``   a radial time-accurate run to T with a fixed dT up to 10, or a
              Courant number up to 100;
* ``square``  a steady state on the 2D square (a coarse mesh).

Each case is run by :func:`dolfinx_halo.simulation.run` into its own
folder; the cases go to the MPI ranks as they come free (:mod:`dolfinx_halo.schedule`; one COMM_SELF
model each).

Then an independent judge (:func:`dolfinx_halo.studies.judge.judge_folder`) reads only the written files
(summary.json's status, and the fields as the run's geometry reads them back:
profile.csv or fields.h5) and recomputes positivity and, for steady states, the
exact balances Gamma mean A = B + q and mean k(e)(1 - e) = -q e_b, q the
geometry's closed-form boundary influx per volume (d V0 in the unit ball,
V0 4 asinh(1) / L on a square of edge L); for completed fixed-step runs it
runs the case again under BDF2's error control and compares the peak of A. A
**silent failure** is a case reported 'steady' or 'completed' that the judge
rejects. The judge's tolerances are JUDGE_MARGIN times the checks' own.

Writes stress.csv (one row a case), summary.json (counts per status, silent
failures, and the same for the cases inside the paper's box) and prints the table.
"""

import os
import time
from typing import Any

import numpy as np
from mpi4py import MPI

from ..case import Case
from ..driver.probe import KINDS
from ..driver.probe import diagnosis_in_words
from ..driver.result import NO_ANSWER, STATUSES
from ..geometry import RADIAL
from ..io.files import write_json, write_rows
from ..parameters import Parameters
from ..simulation import run
from ..solvers import SolverError
from .judge import judge_folder
from ..schedule import last_scheduler, map_jobs

NUS = (0.0, 1.0, 1.4, 2.2, 2.5)
#: a plain steady state whose min A is below -NEGATIVE of its peak is counted (the issue's bar)
NEGATIVE = 0.02
#: pseudo-time steps a steady case may spend (its --max-steps)
STEADY_BUDGET = 2000


def _log_uniform(rng, lo, hi):
    return float(np.exp(rng.uniform(np.log(lo), np.log(hi))))


#: the boxes cases are drawn from: (alpha, M) uniform, (Gamma, V0) log-uniform; the CLI's and the paper's
BOXES = {"cli": {"alpha": (0, 10), "M": (0, 20), "Gamma": (0.05, 50), "V0": (0.01, 20), "B": (0, 5)},
         "paper": {"alpha": (0, 1), "M": (0, 10), "Gamma": (0.1, 10), "V0": (0.1, 10), "B": (0, 1)}}


def sample(n, seed=0, cells=40, square_cells=16, box="cli") -> list[tuple[int, str, Case]]:
    """``n`` cases (index, kind, Case) from the box ``box`` (BOXES), reproducible from ``seed``."""
    rng = np.random.default_rng(seed)
    b = BOXES[box]
    cases = []
    for i in range(n):
        u = rng.uniform()
        kind = "steady" if u < 0.6 else "fixed" if u < 0.9 else "square"
        params = Parameters(
            alpha=float(rng.uniform(*b["alpha"])), Gamma=_log_uniform(rng, *b["Gamma"]),
            V0=_log_uniform(rng, *b["V0"]), M=float(rng.uniform(*b["M"])), B=float(rng.uniform(*b["B"])),
            nu=float(rng.choice(NUS)),
            e_b=_log_uniform(rng, 0.01, 100), relaxation=str(rng.choice(["linear", "quadratic"])))
        if kind == "steady":
            case = Case(geometry=str(rng.choice(RADIAL)), params=params, cells=cells, steady=True,
                        max_steps=STEADY_BUDGET)
        elif kind == "square":
            case = Case(geometry="square", params=params, cells=square_cells, steady=True, stability=False,
                        max_steps=STEADY_BUDGET)
        else:
            T = _log_uniform(rng, 0.5, 20)
            by_dt = rng.uniform() < 0.5
            case = Case(geometry=str(rng.choice(RADIAL)), params=params, cells=cells, T=T,
                        dt=_log_uniform(rng, 0.01, 10) if by_dt else None,
                        cfl=None if by_dt else _log_uniform(rng, 0.5, 100), output_interval=T)
        cases.append((i, kind, case))
    return cases


def in_paper_box(row) -> bool:
    """True when a case's parameters lie in the paper's box (BOXES['paper'])."""
    return all(lo <= float(row[k]) <= hi for k, (lo, hi) in BOXES["paper"].items())


def box_counts(rows) -> dict[str, Any]:
    """Points, statuses and no-answer diagnoses of the rows in the paper's box."""
    mine = [r for r in rows if in_paper_box(r)]
    return {"points": len(mine), "counts": {st: sum(r["status"] == st for r in mine) for st in (*STATUSES, "invalid")},
            "diagnoses": {k: sum(r["diagnosis"] == k for r in mine) for k in KINDS},
            "solver_failures": [r["index"] for r in mine if r["diagnosis"] == "solver_failure"]}


def reached_counts(rows) -> dict[str, Any]:
    """Of the radial steady cases that found a steady state (answered, or made unresolved by what the
    start does): how many the start reaches (true), does not (false: it collapses, settles elsewhere
    or oscillates) and how many were not decided (null)."""
    mine = [r for r in rows if r["kind"] == "steady" and (r["status"] == "steady" or r["from_start"])]
    return {"true": sum(r["reached_from_start"] is True for r in mine),
            "false": sum(r["reached_from_start"] is False for r in mine),
            "null": sum(r["reached_from_start"] is None for r in mine),
            "null_cases": [r["index"] for r in mine if r["reached_from_start"] is None]}


def run_one(index, kind, case, out) -> dict[str, Any]:
    """Run one case into out/cNNNN; returns its row (the run's facts)."""
    folder = os.path.join(out, f"c{index:04d}")
    wall0 = time.perf_counter()
    row = {"index": index, "kind": kind, "geometry": case.geometry, "cells": case.cells,
           **{k: v for k, v in case.params.as_dict().items()}, "T": case.T, "dt": case.dt, "cfl": case.cfl,
           "folder": folder}
    try:
        summary: Any = run(case, folder, comm=MPI.COMM_SELF, log=lambda *a, **k: None).summary
        diagnosis = summary.get("diagnosis") or {}
        row.update(status=summary["status"], failed_checks=",".join(summary.get("failed_checks") or []),
                   cells_used=summary["cells"], message=summary["message"][:300],
                   found_by_probe=bool(summary.get("found_by_probe")), diagnosis=diagnosis.get("kind", ""),
                   why=diagnosis_in_words(diagnosis)[:300] if diagnosis else "",
                   negative_steady=bool(summary["status"] == "steady"
                                        and summary["min_A"] < -NEGATIVE * abs(summary["peak_A"])),
                   reached_from_start=summary.get("reached_from_start"),
                   from_start=(summary.get("from_start") or {}).get("kind", ""))
    except SolverError as err:  # a solve with no solution (e.g. a factorisation of non-finite entries)
        row.update(status="diverged", failed_checks="", cells_used=case.cells, message=str(err)[:300],
                   found_by_probe=False, diagnosis="solver_failure", why=f"solver failure: {err}"[:300],
                   negative_steady=False, reached_from_start=None, from_start="")
    except ValueError as err:  # a case the model is not defined for (e.g. 2 eta + eta' <= 0)
        row.update(status="invalid", failed_checks="", cells_used=case.cells, message=str(err)[:300],
                   found_by_probe=False, diagnosis="", why="", negative_steady=False, reached_from_start=None, from_start="")
    row["wall_s"] = time.perf_counter() - wall0
    return row


def run_stress(out, points=500, seed=0, quick=False, comm=MPI.COMM_WORLD, log=print, box="cli") -> dict[str, Any]:
    """Run the suite into ``out`` on cases from ``box`` (BOXES); returns its summary (every rank)."""
    if quick:
        points = min(points, 40)
    cases = sample(points, seed, cells=30 if quick else 40, square_cells=8 if quick else 16, box=box)
    if comm.rank == 0:
        os.makedirs(out, exist_ok=True)
    comm.barrier()
    log(f"stress: {len(cases)} cases on {comm.size} rank(s), seed {seed}")
    wall0 = time.perf_counter()

    def judged(job) -> dict[str, Any]:
        row = run_one(*job, out)  # type: ignore[call-arg]  # (mypy: *Any fills every parameter)
        written = os.path.exists(os.path.join(row["folder"], "summary.json"))  # not if a solve raised
        verdict, reason = judge_folder(row["folder"]) if written else ("n/a", row["status"])
        row.update(judge=verdict, judge_reason=reason,
                   silent=bool(verdict == "bad" and row["status"] in ("steady", "completed")))
        return row

    rows = map_jobs(judged, cases, comm)  # each case on one rank's COMM_SELF, the next to the first free
    counts = {st: sum(r["status"] == st for r in rows) for st in (*STATUSES, "invalid")}
    by_kind = {k: {st: sum(r["status"] == st and r["kind"] == k for r in rows) for st in (*STATUSES, "invalid")}
               for k in ("steady", "fixed", "square")}
    silent = [r for r in rows if r["silent"]]
    summary = {"points": len(rows), "seed": seed, "box": box, "ranks": comm.size, "scheduler": last_scheduler(),
               "quick": quick, "counts": counts,
               "by_kind": by_kind, "silent_failures": len(silent),
               "silent": [{k: r[k] for k in ("index", "kind", "geometry", "status", "judge_reason", "folder")}
                          for r in silent],
               "refined": sum(r["cells_used"] != r["cells"] for r in rows),
               "found_by_probe": sum(r["found_by_probe"] for r in rows),
               "no_answer": sum(r["status"] in NO_ANSWER for r in rows),
               "diagnoses": {k: sum(r["diagnosis"] == k for r in rows) for k in KINDS},
               "undiagnosed": sum(r["status"] in NO_ANSWER and not r["diagnosis"]
                                  for r in rows),
               "negative_steady": sum(r["negative_steady"] for r in rows),
               "reached_from_start": reached_counts(rows),
               "paper_box": box_counts(rows),
               "wall_s": time.perf_counter() - wall0}
    if comm.rank == 0:
        write_rows(os.path.join(out, "stress.csv"), rows)
    write_json(os.path.join(out, "summary.json"), summary, comm)
    log(table(summary))
    return summary


def table(summary) -> str:
    """The printed table: counts per status and kind, and the silent failures."""
    lines = [f"{'kind':8s} " + " ".join(f"{st:>10s}" for st in (*STATUSES, "invalid"))]
    for kind, counts in summary["by_kind"].items():
        lines.append(f"{kind:8s} " + " ".join(f"{counts[st]:10d}" for st in (*STATUSES, "invalid")))
    lines.append(f"{'all':8s} " + " ".join(f"{summary['counts'][st]:10d}" for st in (*STATUSES, "invalid")))
    d = summary["diagnoses"]
    lines.append(f"no answer: {summary['no_answer']} of {summary['points']}: " +
                 ", ".join(f"{k.replace('_', ' ')} {d[k]}" for k in KINDS if k != "settles") +
                 f", undiagnosed {summary['undiagnosed']}; answers found by the probe's time loop: "
                 f"{summary['found_by_probe']}; plain steady states with min A < -{100 * NEGATIVE:g} % of the peak: "
                 f"{summary['negative_steady']}")
    box = summary.get("paper_box")
    if box:
        lines.append(f"the paper's box (alpha <= 1, M <= 10, Gamma and V0 in 0.1-10, B <= 1): {box['points']} points, "
                     f"{box['counts']['steady'] + box['counts']['completed']} answered, solver failures "
                     f"{box['diagnoses']['solver_failure']}" +
                     (f" (cases {', '.join(map(str, box['solver_failures']))})" if box["solver_failures"] else ""))
    reached = summary.get("reached_from_start")
    if reached:
        lines.append(f"radial steady states and the uniform start: reached {reached['true']}, not reached "
                     f"{reached['false']}, not decided {reached['null']}")
    lines.append(f"silent failures (reported steady/completed, rejected by the judge): "
                 f"{summary['silent_failures']} of {summary['points']}; refined: {summary['refined']}; "
                 f"{summary['wall_s']:.0f} s on {summary['ranks']} rank(s)")
    for s in summary["silent"]:
        lines.append(f"  SILENT {s['index']} {s['kind']} {s['geometry']}: {s['judge_reason']} ({s['folder']})")
    return "\n".join(lines)
