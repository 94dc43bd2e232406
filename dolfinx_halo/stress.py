"""The stability stress suite: ``python -m dolfinx_halo stress``.

Random cases from the box the CLI documents (alpha 0-10, Gamma 0.05-50, V0
0.01-20, M 0-20, B 0-5, nu in {0, 1, 7/5, 11/5, 5/2}, both relaxation laws,
e_b 0.01-100; log-uniform where the range spans decades), three kinds:

* ``steady``  a radial steady state (strip, cylinder or sphere; Newton, the default
              refinement);
* ``fixed``   a radial time-accurate run to T with a fixed dT up to 10, or a
              Courant number up to 100;
* ``square``  a steady state on the 2D square (a coarse mesh).

Each case is run by :func:`dolfinx_halo.simulation.run_case` into its own
folder; the cases are dealt to the MPI ranks (one COMM_SELF model each).

Then an independent judge (:func:`judge`) reads only the written files
(summary.json's status, profile.csv, fields.h5) and recomputes positivity
and, for steady states, the exact balances of the unit ball (mean A =
(d V0 + B) / Gamma, and the integrated relaxation law = -d V0 e_b) or of the
square (boundary influx V0 * 4 L asinh(1)); for completed fixed-step runs it
runs the case again with a 4x smaller step and compares the peak of A. A
**silent failure** is a case reported 'steady' or 'completed' that the judge
rejects. The judge's tolerances are JUDGE_MARGIN times the checks' own.

Writes stress.csv (one row a case), summary.json (counts per status, silent
failures) and prints the table.
"""

import json
import os
import time
from dataclasses import replace

import numpy as np
from mpi4py import MPI

from .checks import BALANCE, POSITIVITY, POSITIVITY_CORE_CELLS
from .output import read_csv, write_json
from .parameters import Parameters
from .simulation import Case, run_case
from .solvers import SolverError

NUS = (0.0, 1.0, 1.4, 2.2, 2.5)
RADIAL = ("strip", "cylinder", "sphere")
JUDGE_MARGIN = 2.0
#: a completed fixed-step run agrees with the 4x finer step to this (peak of A)
TIME_ACCURACY = 0.05
#: pseudo-time steps a steady case may spend (its --max-steps)
STEADY_BUDGET = 2000
STATUSES = ("steady", "completed", "unresolved", "not_steady", "diverged")


def _log_uniform(rng, lo, hi):
    return float(np.exp(rng.uniform(np.log(lo), np.log(hi))))


def sample(n, seed=0, cells=40, square_cells=16):
    """``n`` cases (index, kind, Case), reproducible from ``seed``."""
    rng = np.random.default_rng(seed)
    cases = []
    for i in range(n):
        u = rng.uniform()
        kind = "steady" if u < 0.6 else "fixed" if u < 0.9 else "square"
        params = Parameters(
            alpha=float(rng.uniform(0, 10)), Gamma=_log_uniform(rng, 0.05, 50), V0=_log_uniform(rng, 0.01, 20),
            M=float(rng.uniform(0, 20)), B=float(rng.uniform(0, 5)), nu=float(rng.choice(NUS)),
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


def run_one(index, kind, case, out):
    """Run one case into out/cNNNN; returns its row (the run's facts)."""
    folder = os.path.join(out, f"c{index:04d}")
    wall0 = time.perf_counter()
    row = {"index": index, "kind": kind, "geometry": case.geometry, "cells": case.cells,
           **{k: v for k, v in case.params.as_dict().items()}, "T": case.T, "dt": case.dt, "cfl": case.cfl,
           "folder": folder}
    try:
        summary = run_case(case, folder, comm=MPI.COMM_SELF, log=lambda *a, **k: None)
        row.update(status=summary["status"], failed_checks=",".join(summary.get("failed_checks") or []),
                   cells_used=summary["cells"], message=summary["message"][:300])
    except SolverError as err:  # a solve with no solution (e.g. a factorisation of non-finite entries)
        row.update(status="diverged", failed_checks="", cells_used=case.cells, message=str(err)[:300])
    except ValueError as err:  # a case the model is not defined for (e.g. 2 eta + eta' <= 0)
        row.update(status="invalid", failed_checks="", cells_used=case.cells, message=str(err)[:300])
    row["wall_s"] = time.perf_counter() - wall0
    return row


# -- the judge: only the written files --------------------------------------------
def judge(folder, rerun=True):
    """(verdict, reason) of the judge for one run folder: 'ok', or 'bad' with the
    reason, recomputed from summary.json, profile.csv and fields.h5."""
    with open(os.path.join(folder, "summary.json")) as f:
        s = json.load(f)
    if s["status"] not in ("steady", "completed"):
        return "n/a", s["status"]
    p = s["params"]
    if s["radial"]:
        prof = read_csv(os.path.join(folder, "profile.csv"))
        r, A, e = prof["r"], prof["A"], prof["e"]
        d = s["dimension"]
    else:
        r, A, e, area = _square_fields(folder, s)
        d = None
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(e))):
        return "bad", "non-finite values"
    outside = r >= (POSITIVITY_CORE_CELLS - 0.5) / s["cells"] - 1e-12  # the centre core: see dolfinx_halo.checks
    lo, hi = A[outside].min(), A[outside].max()
    if lo < -JUDGE_MARGIN * POSITIVITY * hi:
        return "bad", f"positivity: min A {lo:.3g}, max A {hi:.3g}"
    if s["status"] == "steady":
        tol = JUDGE_MARGIN * BALANCE
        if s["radial"]:
            mean_A = _mean_over_ball(r, A, d)
            mean_relax = _mean_over_ball(r, e, d, lambda u: _relaxation(u, p["relaxation"]))
            supply_A = d * p["V0"] + p["B"]
            influx_e = d * p["V0"] * p["e_b"]
        else:
            mean_A, mean_relax = area  # (mean A, mean relaxation) over the square
            L = s["case"]["extent"][0] if s["case"].get("extent") else 1.0
            perimeter_flux = 4 * L * np.arcsinh(1.0) / L ** 2
            supply_A = p["B"] + p["V0"] * perimeter_flux
            influx_e = p["V0"] * p["e_b"] * perimeter_flux
        dA = abs(p["Gamma"] * mean_A - supply_A) / supply_A
        if dA > tol:
            return "bad", f"balance of A: Gamma mean A = {p['Gamma'] * mean_A:.4g} against {supply_A:.4g}"
        de = abs(mean_relax + influx_e) / max(influx_e, abs(mean_relax))
        if de > tol:
            return "bad", f"balance of e: mean k(e)(1 - e) = {mean_relax:.4g} against {-influx_e:.4g}"
    elif rerun and s["radial"]:
        return _time_accuracy(folder, s)
    return "ok", ""


def _relaxation(e, law):
    """k(e)(1 - e) of the strain law: linear 1 - e, quadratic (1 - e)|1 - e|."""
    return (1 - e) if law == "linear" else (1 - e) * np.abs(1 - e)


def _mean_over_ball(r, u, d, law=None):
    """Mean over the unit ball of law(u) for the piecewise-linear profile u(r)
    (the P1 field written to profile.csv): int_0^1 law(u) d R^(d-1) dR, by
    3-point Gauss-Legendre in each cell (exact for u R^(d-1), d <= 3). The
    trapezoidal rule is not: next to a singular centre (A(0) ~ 1e5) it was
    off by 15 % where the field's own integral was right."""
    g, wg = np.polynomial.legendre.leggauss(3)
    a, b = r[:-1, None], r[1:, None]
    x = 0.5 * (a + b) + 0.5 * (b - a) * g[None, :]
    t = (x - a) / (b - a)
    ux = u[:-1, None] * (1 - t) + u[1:, None] * t
    fx = ux if law is None else law(ux)
    return float(np.sum(0.5 * (b - a) * wg[None, :] * fx * d * x ** (d - 1)))


def _time_accuracy(folder, s):
    """Run a completed fixed-step case again with a 4x smaller step; compare the peak of A."""
    with open(os.path.join(folder, "case.json")) as f:
        case = Case.from_dict(json.load(f))
    finer = replace(case, dt=s["dt"] / 4, cfl=None, output_interval=case.T)
    again = run_case(finer, os.path.join(folder, "judge_dt4"), comm=MPI.COMM_SELF, log=lambda *a, **k: None)
    if again["status"] != "completed":
        return "bad", f"the 4x smaller step gives status {again['status']}"
    rel = abs(again["peak_A"] - s["peak_A"]) / max(abs(again["peak_A"]), 1e-300)
    if rel > TIME_ACCURACY:
        return "bad", f"time step: peak A {s['peak_A']:.4g}, with dT / 4 {again['peak_A']:.4g}"
    return "ok", ""


def _square_fields(folder, s):
    """Distance from the centre, A, e at the nodes, and (mean A, mean of the
    relaxation law) over the square, from fields.h5 (P1 on the mesh nodes);
    ``s`` the run's summary.json."""
    import h5py

    with h5py.File(os.path.join(folder, "fields.h5"), "r") as h5:
        mesh = h5["Mesh"][next(iter(h5["Mesh"]))]
        x, cells = mesh["geometry"][:], mesh["topology"][:]
        fields = {}
        for name in ("A", "e"):
            group = h5["Function"][name]
            last = sorted(group, key=lambda t: float(t.replace("_", ".")))[-1]
            fields[name] = group[last][:].ravel()
    A, e = fields["A"], fields["e"]
    tri = x[cells][:, :, :2]
    areas = 0.5 * np.abs(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]))
    total = areas.sum()
    mean = lambda f: float(np.sum(areas * f[cells].mean(axis=1)) / total)  # noqa: E731 (P1: exact)
    L = s["case"]["extent"][0] if s["case"].get("extent") else 1.0
    r = np.linalg.norm(x[:, :2] - np.array([L / 2, L / 2]), axis=1)
    return r, A, e, (mean(A), mean(_relaxation(e, s["params"]["relaxation"])))


def run_stress(out, points=500, seed=0, quick=False, comm=MPI.COMM_WORLD, log=print):
    """Run the suite into ``out``; returns its summary (every rank)."""
    if quick:
        points = min(points, 40)
    cases = sample(points, seed, cells=30 if quick else 40, square_cells=8 if quick else 16)
    mine = cases[comm.rank::comm.size]
    if comm.rank == 0:
        os.makedirs(out, exist_ok=True)
    comm.barrier()
    log(f"stress: {len(cases)} cases on {comm.size} rank(s), seed {seed}")
    wall0 = time.perf_counter()
    rows = []
    for index, kind, case in mine:
        row = run_one(index, kind, case, out)
        written = os.path.exists(os.path.join(row["folder"], "summary.json"))  # not if a solve raised
        verdict, reason = judge(row["folder"]) if written else ("n/a", row["status"])
        row.update(judge=verdict, judge_reason=reason,
                   silent=bool(verdict == "bad" and row["status"] in ("steady", "completed")))
        rows.append(row)
    rows = sorted((r for part in comm.allgather(rows) for r in part), key=lambda r: r["index"])
    counts = {st: sum(r["status"] == st for r in rows) for st in (*STATUSES, "invalid")}
    by_kind = {k: {st: sum(r["status"] == st and r["kind"] == k for r in rows) for st in (*STATUSES, "invalid")}
               for k in ("steady", "fixed", "square")}
    silent = [r for r in rows if r["silent"]]
    summary = {"points": len(rows), "seed": seed, "ranks": comm.size, "quick": quick, "counts": counts,
               "by_kind": by_kind, "silent_failures": len(silent),
               "silent": [{k: r[k] for k in ("index", "kind", "geometry", "status", "judge_reason", "folder")}
                          for r in silent],
               "refined": sum(r["cells_used"] != r["cells"] for r in rows),
               "wall_s": time.perf_counter() - wall0}
    if comm.rank == 0:
        _write_table(os.path.join(out, "stress.csv"), rows)
    write_json(os.path.join(out, "summary.json"), summary, comm)
    log(table(summary))
    return summary


def _write_table(path, rows):
    import csv

    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def table(summary):
    """The printed table: counts per status and kind, and the silent failures."""
    lines = [f"{'kind':8s} " + " ".join(f"{st:>10s}" for st in (*STATUSES, "invalid"))]
    for kind, counts in summary["by_kind"].items():
        lines.append(f"{kind:8s} " + " ".join(f"{counts[st]:10d}" for st in (*STATUSES, "invalid")))
    lines.append(f"{'all':8s} " + " ".join(f"{summary['counts'][st]:10d}" for st in (*STATUSES, "invalid")))
    lines.append(f"silent failures (reported steady/completed, rejected by the judge): "
                 f"{summary['silent_failures']} of {summary['points']}; refined: {summary['refined']}; "
                 f"{summary['wall_s']:.0f} s on {summary['ranks']} rank(s)")
    for s in summary["silent"]:
        lines.append(f"  SILENT {s['index']} {s['kind']} {s['geometry']}: {s['judge_reason']} ({s['folder']})")
    return "\n".join(lines)
