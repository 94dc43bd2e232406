"""Run time against error (`python -m dolfinx_halo bench`): work-precision of
the steady solvers on the model's own closed form, the inelastic steady state
(alpha = 0, M = 0; dolfinx_halo.exact) in the strip, cylinder and sphere.

For each case, method and number of cells: the relative, volume-weighted L2
error of A against the exact A, the wall time of the solve and of the whole
run (model set-up included: the forms are compiled once per process, so the
first run of a method carries the JIT cache lookup), and the observed order
between successive resolutions. Only states the driver certifies (status
'steady': Newton's or the loop's residual and every check of
dolfinx_halo.checks passed) are counted; any other is listed with its
status and failed checks and left out of orders and times. Methods: Newton with P1 or P2 transport
(`newton P1`, `newton P2`) and the pseudo-time loop (`pseudo-time P1`).
Not yet here (issue 11): the halo against a self-converged reference, the
merge time, time integrators. Timings are measurements, never test
assertions; the quick run's observed orders are tested.
"""

import os
import time

import numpy as np
from dolfinx import fem
from mpi4py import MPI

from . import exact
from .driver import run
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
TARGETS = (1e-3, 1e-4, 1e-5)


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
    options = {"stability": False} if strategy == "newton" else {"dt": step_size(model, 16.0), "tol": 1e-10}
    result = run(model, strategy, **options)
    wall = time.perf_counter() - start
    d = model.geometry.dim
    error = relative_l2_error(model, exact.density_alpha0(model.ops.r, PARAMS.Gamma, PARAMS.V0, PARAMS.B, d))
    return {"case": f"alpha0 {geometry}", "method": label, "cells": cells, "wall_s": wall,
            "solve_s": result.wall_s, "error": error, "status": result.status,
            "failed_checks": result.failed_checks}


def run_bench(out, quick=False, comm=MPI.COMM_WORLD, log=print):
    """Every case x method x resolution (rank 0 measures; one process, as the
    radial runs are); writes bench.csv, summary.json and bench.png into
    ``out``; returns the summary."""
    rows = []
    if comm.rank == 0:
        for geometry in GEOMETRIES:
            for method in METHODS:
                previous = None
                for cells in QUICK_CELLS if quick else CELLS:
                    row = measure(geometry, method, cells)
                    backed = row["status"] == "steady"  # every check of dolfinx_halo.checks passed
                    row["order"] = np.log2(previous / row["error"]) if previous and backed else np.nan
                    previous = row["error"] if backed else None
                    rows.append(row)
                    log(f"bench: {row['case']:16s} {row['method']:15s} {cells:5d} cells  "
                        + (f"error {row['error']:.3g}  solve {row['solve_s']:.4f} s  whole {row['wall_s']:.3f} s"
                           if backed else f"{row['status']} ({', '.join(row['failed_checks'])}): not counted"))
    rows = comm.bcast(rows, root=0)
    summary = {"params": PARAMS.as_dict(), "quick": quick, "rows": rows, "time_to_error": time_to_error(rows)}
    if comm.rank == 0:
        os.makedirs(out, exist_ok=True)
        _write_table(os.path.join(out, "bench.csv"), rows)
    comm.barrier()
    write_json(os.path.join(out, "summary.json"), summary, comm)
    if comm.rank == 0:
        _plot(rows, os.path.join(out, "bench.png"))
        for key, times in summary["time_to_error"].items():
            words = ", ".join(f"{t}: {'not reached' if s is None else f'{s:.4f} s'}" for t, s in times.items())
            log(f"bench: solve time to error {words}  ({key})")
    return summary


def _write_table(path, rows):
    """bench.csv: case, method, cells, dt (empty: steady), wall_s, solve_s, error, order, status."""
    import csv

    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["case", "method", "cells", "dt", "wall_s", "solve_s", "error", "order", "status"])
        for r in rows:
            writer.writerow([r["case"], r["method"], r["cells"], "", f"{r['wall_s']:.6g}", f"{r['solve_s']:.6g}",
                             f"{r['error']:.6g}", "" if not np.isfinite(r["order"]) else f"{r['order']:.4f}",
                             r["status"]])


def time_to_error(rows):
    """{'case | method': {target: solve seconds to reach it (log-log interpolation), or None}}."""
    table = {}
    for key in sorted({(r["case"], r["method"]) for r in rows}):
        mine = sorted((r for r in rows if (r["case"], r["method"]) == key and r["status"] == "steady"),
                      key=lambda r: r["cells"])
        errors = np.array([r["error"] for r in mine])
        times = np.array([r["solve_s"] for r in mine])
        entry = {}
        for target in TARGETS:
            reach = np.flatnonzero(errors <= target)
            if reach.size == 0:
                entry[f"{target:g}"] = None
                continue
            k = reach[0]
            if k == 0:
                entry[f"{target:g}"] = float(times[0])
                continue
            s = np.log(errors[k - 1] / target) / np.log(errors[k - 1] / errors[k])
            entry[f"{target:g}"] = float(np.exp(np.log(times[k - 1]) + s * np.log(times[k] / times[k - 1])))
        table[f"{key[0]} | {key[1]}"] = entry
    return table


def _plot(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(GEOMETRIES), figsize=(4 * len(GEOMETRIES), 3.5), constrained_layout=True)
    for ax, geometry in zip(axes, GEOMETRIES):
        for label, *_ in METHODS:
            mine = [r for r in rows if r["case"] == f"alpha0 {geometry}" and r["method"] == label]
            ax.loglog([r["solve_s"] for r in mine], [r["error"] for r in mine], "o-", label=label)
        ax.set(title=f"alpha = 0, {geometry}", xlabel="solve wall time (s)", ylabel="relative L2 error of A")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend()
    fig.savefig(path, dpi=120)
    plt.close(fig)
