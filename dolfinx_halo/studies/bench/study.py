"""The bench as a study: every case's rows dealt to the ranks, the table, time to each target
error, the figure and summary.json (see the package's docstring)."""

import os
from typing import Any

import numpy as np
from mpi4py import MPI

from ...io.files import write_json, write_rows
from ...schedule import map_jobs
from .fit import fit_rows
from .merge import merge_rows
from .steady import HALO, PARAMS, halo_rows, steady_rows

TARGETS = (1e-3, 1e-4, 1e-5)


def run_bench(out, quick=False, comm=MPI.COMM_WORLD, log=print) -> dict[str, Any]:
    """Every case x method x resolution; writes bench.csv, summary.json and bench.png into
    ``out``; returns the summary. The radial parts (steady, halo, fit: one process each, as
    the radial runs are) are the scheduler's jobs, one rank each (its own core: the times are
    one process's); the merge runs on every rank of ``comm``."""
    said = log if comm.rank == 0 else (lambda *a, **k: None)
    parts = {"steady": lambda: (steady_rows(quick, said), None), "halo": lambda: halo_rows(quick, said),
             "fit": lambda: fit_rows(quick, said)}
    done = dict(zip(parts, map_jobs(lambda name: parts[name](), list(parts), comm)))
    rows = [row for name in parts for row in done[name][0]]
    reference, fit_targets = done["halo"][1], done["fit"][1]
    merge, limits = merge_rows(out, quick, comm, log)
    rows += merge
    summary = {"params": PARAMS.as_dict(), "halo_params": HALO.as_dict(), "halo_reference": reference,
               "merge_time": limits, "fit_targets": fit_targets, "quick": quick, "rows": rows, "time_to_error": time_to_error(rows)}
    if comm.rank == 0:
        os.makedirs(out, exist_ok=True)
        write_rows(os.path.join(out, "bench.csv"), _table(rows))
    comm.barrier()
    write_json(os.path.join(out, "summary.json"), summary, comm)
    if comm.rank == 0:
        _plot(rows, os.path.join(out, "bench.png"))
        for key, times in summary["time_to_error"].items():
            words = ", ".join(f"{t}: {'not reached' if s is None else f'{s:.4f} s'}" for t, s in times.items())
            log(f"bench: time to error {words}  ({key}; solve time, or the whole run for the merge)")
    return summary


def _table(rows):
    """bench.csv's rows: case, method, cells, dt (empty: steady), wall_s, solve_s, error, order, status, value."""
    def order(r) -> str:
        o = r.get("order")
        return "" if o is None or not np.isfinite(o) else f"{o:.4f}"
    return [{"case": r["case"], "method": r["method"], "cells": r["cells"], "dt": r.get("dt", ""),
             "wall_s": f"{r['wall_s']:.6g}", "solve_s": f"{r['solve_s']:.6g}", "error": f"{r['error']:.6g}",
             "order": order(r), "status": r["status"], "value": "" if r.get("value") is None else f"{r['value']:.8g}"}
            for r in rows]


def time_to_error(rows) -> dict[str, dict[str, float | None]]:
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
        entry: dict[str, float | None] = {}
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

    cases = list(dict.fromkeys(r["case"] for r in rows))  # in the order measured
    fig, axes = plt.subplots(1, len(cases), figsize=(4 * len(cases), 3.5), constrained_layout=True)
    for ax, case in zip(axes, cases):
        for label in dict.fromkeys(r["method"] for r in rows if r["case"] == case):
            mine = [r for r in rows if r["case"] == case and r["method"] == label and r["error"] > 0]
            merge = case.startswith("merge")
            ax.loglog([r["wall_s" if merge else "solve_s"] for r in mine], [r["error"] for r in mine], "o-",
                      label=label)
        merge = case.startswith("merge")
        ax.set(title=case, xlabel=("whole run" if merge else "solve") + " wall time (s)",
               ylabel="relative error of the merge time" if merge else
               "largest relative error of the estimates" if case.startswith("fit") else "relative L2 error of A")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.savefig(path, dpi=120)
    plt.close(fig)
