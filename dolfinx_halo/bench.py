"""Run time against error (`python -m dolfinx_halo bench`): work-precision of
the solvers on the model's own references:

* 'alpha0 GEOMETRY': the closed-form inelastic steady state (alpha = 0, M = 0;
  dolfinx_halo.exact) in the strip, cylinder and sphere;
* 'halo sphere': the paper's halo (alpha 0.1, Gamma 2.5, V0 1, nu 1) against a
  self-converged reference (Newton, P2 transport, REFERENCE_CELLS cells; its own
  error estimated by Richardson from half the cells, in summary.json), with the
  factorisation as a method too (PETSc's LU, the default on radial meshes, and
  MUMPS);
* 'merge N': demo_merge's merge time at N cells per unit length, against its
  dT -> 0 extrapolation (adaptive BDF2 over rtol, backward Euler over dT,
  Richardson with the observed order of the three finest) and, in the full
  run, over h at the finest rtol (16, 32, 64 cells).

For each case, method and number of cells: the relative, volume-weighted L2
error of A against the exact A, the wall time of the solve and of the whole
run (model set-up included: the forms are compiled once per process, so the
first run of a method carries the JIT cache lookup), and the observed order
between successive resolutions. Only states the driver certifies (status
'steady': Newton's or the loop's residual and every check of
dolfinx_halo.checks passed) are counted; any other is listed with its
status and failed checks and left out of orders and times. Methods: Newton with P1 or P2 transport
(`newton P1`, `newton P2`) and the pseudo-time loop (`pseudo-time P1`).
The relative L2 error against a reference on a nested finer mesh is exact:
the coarse Lagrange field is evaluated at the fine mesh's Gauss points.
Timings are measurements, never test assertions; the quick run's observed
orders are tested.
"""

import os
import time

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI

from . import exact
from .driver import run
from .evaluation import radial_profile
from .meshes import get_geometry
from .model import Model
from .output import write_json
from .parameters import Parameters
from .timestepping import step_size

#: the closed-form case: a smooth A = c + (1 - c) R^(Gamma/V0 - d) with B > 0
PARAMS = Parameters(alpha=0.0, M=0.0, Gamma=1.5, V0=0.2, B=0.5)
GEOMETRIES = ("strip", "cylinder", "sphere")
#: (label, strategy, degree of A and e)
METHODS = (("newton P1", "newton", 1), ("newton P2", "newton", 2), ("pseudo-time P1", "pseudo-time", 1))
CELLS, QUICK_CELLS = (20, 40, 80, 160, 320, 640), (20, 40, 80)
#: the closed form on the gmsh meshes: (geometry, method, cells = 1/h, quick cells); the ball by
#: the pseudo-time loop (its default: a factorisation of the 3D coupled Jacobian is costly)
MESH_CASES = (("disk", ("newton P1", "newton", 1), (8, 16, 32), (8, 16)),
              ("ball", ("pseudo-time P1", "pseudo-time", 1), (8, 12), ()))
TARGETS = (1e-3, 1e-4, 1e-5)
#: the halo case, its methods (label, degree, factorisation) and its reference
HALO = Parameters(alpha=0.1, Gamma=2.5, V0=1.0, M=0.0, B=0.0, nu=1.0)
HALO_METHODS = (("newton P1", 1, None), ("newton P2", 2, None), ("newton P1 mumps", 1, "mumps"))
REFERENCE_CELLS, QUICK_REFERENCE_CELLS = 2560, 640
#: the merge: BDF2 at MERGE_RTOL with steps of at most MERGE_STEPS (the quick run: all but the
#: last), backward Euler at Courant numbers MERGE_CFL, and in the full run BDF2 at MERGE_RTOLS
#: alone and demo_merge's own settings at MERGE_H_CELLS
MERGE_RTOL, MERGE_STEPS = 1e-3, (0.16, 0.08, 0.04, 0.02)
MERGE_CFL = (1.0, 0.5, 0.25)
MERGE_RTOLS = (8e-3, 1e-3, 1.25e-4)
MERGE_CELLS, QUICK_MERGE_CELLS = 64, 16
MERGE_H_CELLS = (16, 32, 64)


def relative_l2_error(model, exact_A):
    """|A - exact| / |exact| in the volume-weighted L2 norm."""
    ops = model.ops
    num = fem.assemble_scalar(fem.form((model.A - exact_A) ** 2 * ops.J * ops.dx))
    den = fem.assemble_scalar(fem.form(exact_A ** 2 * ops.J * ops.dx))
    num, den = (model.comm.allreduce(v, op=MPI.SUM) for v in (num, den))
    return float(np.sqrt(num / den))


def measure(geometry, method, cells, comm=MPI.COMM_SELF):
    """One row: the closed-form case solved by ``method`` on ``cells`` cells."""
    label, strategy, degree = method
    start = time.perf_counter()
    model = Model(get_geometry(geometry), PARAMS, cells, degree, comm=comm)
    radial = model.geometry.radial
    options = ({"stability": False} if strategy == "newton" else
               {"dt": step_size(model, 16.0 if radial else 4.0), "tol": 1e-10 if radial else 1e-8, "T_max": 300})
    result = run(model, strategy, **options)
    wall = time.perf_counter() - start
    d = model.geometry.dim
    r = model.ops.r if radial else ufl.sqrt(ufl.dot(model.ops.x, model.ops.x))
    error = relative_l2_error(model, exact.density_alpha0(r, PARAMS.Gamma, PARAMS.V0, PARAMS.B, d))
    return {"case": f"alpha0 {geometry}", "method": label, "cells": cells, "wall_s": wall,
            "solve_s": result.wall_s, "error": error, "status": result.status,
            "failed_checks": result.failed_checks}


def radial_state(geometry, params, cells, degree, factorisation=None, comm=MPI.COMM_SELF):
    """(row facts, sorted dof coordinates, A there) of a Newton steady state;
    ``factorisation`` overrides the direct solver package of every solve."""
    from petsc4py import PETSc

    keys = [f"{prefix}pc_factor_mat_solver_type" for prefix in ("halo_snes_", "halo_V_")]
    if factorisation:
        for key in keys:
            PETSc.Options()[key] = factorisation
    try:
        start = time.perf_counter()
        model = Model(get_geometry(geometry), params, cells, degree, comm=comm)
        result = run(model, "newton", stability=False)
        wall = time.perf_counter() - start
    finally:
        for key in keys:
            PETSc.Options().delValue(key)
    profile = radial_profile({"A": model.A})  # sorted by R (one process)
    facts = {"cells": cells, "wall_s": wall, "solve_s": result.wall_s, "status": result.status,
             "failed_checks": result.failed_checks}
    return facts, profile["r"], profile["A"]


def nested_l2_error(coarse, degree, fine, fine_degree, d):
    """Relative, volume-weighted L2 distance of two Lagrange fields on nested
    uniform interval meshes of [0, 1] (each (sorted nodes, values)), exact up
    to rounding: Gauss points of the fine cells, weight R^(d-1)."""
    xf, vf = fine
    n = (len(xf) - 1) // fine_degree
    g, w = np.polynomial.legendre.leggauss(fine_degree + 3)
    xq = ((np.arange(n)[:, None] + (g[None, :] + 1.0) / 2.0) / n).ravel()
    wq = np.tile(w / 2.0, n) / n * xq ** (d - 1)
    ref = _lagrange(xf, vf, fine_degree, xq)
    return float(np.sqrt(np.sum(wq * (_lagrange(*coarse, degree, xq) - ref) ** 2) / np.sum(wq * ref ** 2)))


def _lagrange(nodes, values, k, x):
    """The degree-k Lagrange field of (sorted) nodes on a uniform mesh, at x."""
    n = (len(nodes) - 1) // k
    cell = np.minimum((x * n).astype(int), n - 1)
    out = np.zeros_like(x)
    for j in range(k + 1):
        lj = np.ones_like(x)
        for m in range(k + 1):
            if m != j:
                lj *= (x - nodes[k * cell + m]) / (nodes[k * cell + j] - nodes[k * cell + m])
        out += lj * values[k * cell + j]
    return out


def halo_rows(quick, log):
    """The halo case: every method and resolution against the reference, and the
    reference's own error (Richardson from half its cells, P2: order 3)."""
    cells_ref = QUICK_REFERENCE_CELLS if quick else REFERENCE_CELLS
    (facts, *fine), (half_facts, *half) = (radial_state("sphere", HALO, n, 2) for n in (cells_ref, cells_ref // 2))
    for f in (facts, half_facts):  # a reference is a certified state, or there is no bench of this case
        if f["status"] != "steady":
            raise RuntimeError(f"bench: the halo reference at {f['cells']} cells is {f['status']} "
                               f"({', '.join(f['failed_checks'])}): no reference to measure against")
    ref_error = nested_l2_error(half, 2, fine, 2, 3) / (2 ** 3 - 1)
    rows = []
    for label, degree, factorisation in HALO_METHODS:
        previous = None
        for cells in QUICK_CELLS if quick else CELLS:
            facts, *state = radial_state("sphere", HALO, cells, degree, factorisation)
            row = {"case": "halo sphere", "method": label, **facts,
                   "error": nested_l2_error(state, degree, fine, 2, 3)}
            backed = row["status"] == "steady"
            row["order"] = np.log2(previous / row["error"]) if previous and backed else np.nan
            previous = row["error"] if backed else None
            rows.append(row)
            log(f"bench: halo sphere      {label:15s} {cells:5d} cells  error {row['error']:.3g}  "
                f"solve {row['solve_s']:.4f} s  ({row['status']})")
    return rows, {"cells": cells_ref, "degree": 2, "error_estimate": ref_error}


def merge_rows(out, quick, comm, log):
    """demo_merge's merge time over the largest BDF2 step (rtol MERGE_RTOL),
    over dT of backward Euler and, in the full run, over rtol alone and over
    h; each series against its own Richardson extrapolation (the observed
    order of its three finest members)."""
    from dataclasses import replace

    from .demos import demo_merge
    from .scenes import scene_case

    base = scene_case(demo_merge, quick)
    cells = QUICK_MERGE_CELLS if quick else MERGE_CELLS
    model = None

    def one(series, case, label, dt=""):
        nonlocal model
        start = time.perf_counter()
        folder = os.path.join(out, "runs", f"merge_{case.cells}_{len(rows)}")
        reuse = model if model is not None and model.cells == case.cells else None
        monitor, summary = demo_merge.merge_run(case, folder, comm, log=lambda *a: None, model=reuse,
                                                stop_after=0.0)
        model = summary.model
        row = {"case": f"merge {case.cells}" if series != "h" else "merge h", "method": label,
               "cells": case.cells, "dt": dt, "wall_s": time.perf_counter() - start,
               "solve_s": summary["solve_wall_s"], "value": monitor.merge_time, "series": series,
               "status": summary["status"], "failed_checks": summary["failed_checks"]}
        log(f"bench: {row['case']:9s} {label:30s} merge time {monitor.merge_time}  ({row['wall_s']:.1f} s, "
            f"{summary['status']})")
        rows.append(row)

    rows = []
    for h in MERGE_STEPS[:-1] if quick else MERGE_STEPS:
        one("max step", replace(base, cells=cells, rtol=MERGE_RTOL, dt=h), f"bdf2 rtol {MERGE_RTOL:g} dT<={h:g}",
            f"<= {h:g}")
    for f in MERGE_CFL:
        one("backward Euler", replace(base, cells=cells, rtol=None, dt=None, cfl=f), f"backward Euler cfl {f:g}",
            f"{f:g} h/V0")
    if not quick:
        for r in MERGE_RTOLS:
            one("rtol", replace(base, cells=cells, rtol=r, dt=None), f"bdf2 rtol {r:g}")
        for n in MERGE_H_CELLS:
            one("h", replace(base, cells=n), f"bdf2 rtol {base.rtol:g} dT<={base.dt:g}")
    limits = {}
    for name in dict.fromkeys(r["series"] for r in rows):
        mine = [r for r in rows if r["series"] == name]
        backed = [r["value"] if r["status"] == "completed" else None for r in mine]  # every check passed
        limit, order = richardson(backed, 8.0 if name == "rtol" else 2.0)
        limits[name] = {"extrapolated": limit, "observed_order": order, "values": [r["value"] for r in mine],
                        "refinement": {"rtol": "rtol / 8", "h": "h / 2"}.get(name, "dT / 2")}
        for r in mine:
            r["error"] = abs(r["value"] - limit) / abs(limit) if limit and r["value"] is not None else np.nan
            r["order"] = order
    return rows, limits


#: an observed order below this is no convergence: no limit is extrapolated
MIN_ORDER = 0.5


def richardson(values, ratio):
    """(limit, observed order) of a sequence refined by ``ratio`` each time
    (the three last values: order p = log(d1 / d2) / log(ratio)); the limit is
    None when one of them is None (not backed by its checks) or the
    differences do not shrink at order MIN_ORDER or more."""
    v = list(values[-3:])
    if len(v) < 3 or any(x is None for x in v):
        return None, None
    d1, d2 = v[-2] - v[-3], v[-1] - v[-2]
    if d2 == 0:
        return float(v[-1]), None
    if d1 / d2 <= 1:
        return None, None
    p = np.log(d1 / d2) / np.log(ratio)
    if p < MIN_ORDER:
        return None, float(p)
    return float(v[-1] + d2 / (ratio ** p - 1.0)), float(p)


def run_bench(out, quick=False, comm=MPI.COMM_WORLD, log=print):
    """Every case x method x resolution (rank 0 measures; one process, as the
    radial runs are); writes bench.csv, summary.json and bench.png into
    ``out``; returns the summary. The merge runs on every rank of ``comm``."""
    rows, reference = [], None
    if comm.rank == 0:
        series = [(g, m, QUICK_CELLS if quick else CELLS) for g in GEOMETRIES for m in METHODS]
        series += [(g, m, few if quick else many) for g, m, many, few in MESH_CASES]
        for geometry, method, resolutions in series:
            previous = None
            for cells in resolutions:
                row = measure(geometry, method, cells)
                backed = row["status"] == "steady"  # every check of dolfinx_halo.checks passed
                row["order"] = (np.log(previous[0] / row["error"]) / np.log(cells / previous[1])
                                if previous and backed else np.nan)
                previous = (row["error"], cells) if backed else None
                rows.append(row)
                log(f"bench: {row['case']:16s} {row['method']:15s} {cells:5d} cells  "
                    + (f"error {row['error']:.3g}  solve {row['solve_s']:.4f} s  whole {row['wall_s']:.3f} s"
                       if backed else f"{row['status']} ({', '.join(row['failed_checks'])}): not counted"))
        halo, reference = halo_rows(quick, log)
        rows += halo
    rows, reference = comm.bcast((rows, reference), root=0)
    merge, limits = merge_rows(out, quick, comm, log)
    rows += merge
    summary = {"params": PARAMS.as_dict(), "halo_params": HALO.as_dict(), "halo_reference": reference,
               "merge_time": limits, "quick": quick, "rows": rows, "time_to_error": time_to_error(rows)}
    if comm.rank == 0:
        os.makedirs(out, exist_ok=True)
        _write_table(os.path.join(out, "bench.csv"), rows)
    comm.barrier()
    write_json(os.path.join(out, "summary.json"), summary, comm)
    if comm.rank == 0:
        _plot(rows, os.path.join(out, "bench.png"))
        for key, times in summary["time_to_error"].items():
            words = ", ".join(f"{t}: {'not reached' if s is None else f'{s:.4f} s'}" for t, s in times.items())
            log(f"bench: time to error {words}  ({key}; solve time, or the whole run for the merge)")
    return summary


def _write_table(path, rows):
    """bench.csv: case, method, cells, dt (empty: steady), wall_s, solve_s, error, order, status."""
    import csv

    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["case", "method", "cells", "dt", "wall_s", "solve_s", "error", "order", "status", "value"])
        for r in rows:
            order = r.get("order")
            writer.writerow([r["case"], r["method"], r["cells"], r.get("dt", ""), f"{r['wall_s']:.6g}",
                             f"{r['solve_s']:.6g}", f"{r['error']:.6g}",
                             "" if order is None or not np.isfinite(order) else f"{order:.4f}", r["status"],
                             "" if r.get("value") is None else f"{r['value']:.8g}"])


def time_to_error(rows):
    """{'case | method': {target: seconds to reach it (log-log interpolation), or None}}:
    solve time of the steady methods (each a family of resolutions); for the merge,
    whole-run time of each series (a family of step sizes), against the relative
    error of the merge time."""
    table = {}
    key_of = lambda r: (r["case"], r.get("series") or r["method"])  # noqa: E731
    for key in sorted({key_of(r) for r in rows}):
        mine = [r for r in rows if key_of(r) == key and r["status"] in ("steady", "completed")
                and np.isfinite(r["error"])]
        timing = "wall_s" if "series" in (mine[0] if mine else {}) else "solve_s"
        mine.sort(key=lambda r: r[timing])
        errors = np.array([r["error"] for r in mine])
        times = np.array([r[timing] for r in mine])
        entry = {}
        for target in TARGETS:
            reach = np.flatnonzero(errors <= target)
            if reach.size == 0:
                entry[f"{target:g}"] = None
                continue
            k = reach[0]
            if k == 0 or errors[k - 1] <= errors[k]:
                entry[f"{target:g}"] = float(times[k])
                continue
            s = np.log(errors[k - 1] / target) / np.log(errors[k - 1] / errors[k])
            entry[f"{target:g}"] = float(np.exp(np.log(times[k - 1]) + s * np.log(times[k] / times[k - 1])))
        table[f"{key[0]} | {key[1]}"] = entry
    return table


def _plot(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cases = [f"alpha0 {g}" for g in GEOMETRIES] + sorted({r["case"] for r in rows if r["case"] in
                                                          ("alpha0 disk", "alpha0 ball")}) + ["halo sphere"] + sorted(
        {r["case"] for r in rows if r["case"].startswith("merge")})
    fig, axes = plt.subplots(1, len(cases), figsize=(4 * len(cases), 3.5), constrained_layout=True)
    for ax, case in zip(axes, cases):
        for label in dict.fromkeys(r["method"] for r in rows if r["case"] == case):
            mine = [r for r in rows if r["case"] == case and r["method"] == label and r["error"] > 0]
            merge = case.startswith("merge")
            ax.loglog([r["wall_s" if merge else "solve_s"] for r in mine], [r["error"] for r in mine], "o-",
                      label=label)
        merge = case.startswith("merge")
        ax.set(title=case, xlabel=("whole run" if merge else "solve") + " wall time (s)",
               ylabel="relative error of the merge time" if merge else "relative L2 error of A")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.savefig(path, dpi=120)
    plt.close(fig)
