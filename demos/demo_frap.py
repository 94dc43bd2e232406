"""demo_frap: fluorescence recovery after photobleaching (FRAP) of the sphere's halo.

At demo_halo's parameters (alpha = 0.1, Gamma = 2.5, V0 = 1, M = B = 0, nu = 1) the
steady state is bleached at T = 0 in two regions: a central spot (R < 0.25) and a
shell across the halo (0.45 < R < 0.6). The actin is untouched, so the state stays
steady and the bleached material disassembles at Gamma while it flows inward; the
recovery F(T) (0 just after the bleach, 1 before it) of each region follows from the
steady V and A (dolfinx_halo.studies.frap; docs/numerics.md, "FRAP"). The steady
state is solved (and certified) on the scene's cells, twice and four times them: each half
time comes with its last change (its error bar), the observed order and the Richardson
limit; in time no error is made (no time steps: T enters the characteristics of the
piecewise-linear V in closed form, and the decay exp(-Gamma T) exactly). Writes the three
runs' folders, frap.csv (T and each region's F on the finest mesh), frap.png and
verdict.json (the half-recovery times, errors, orders and limits; whether the spot recovers
as 1 - exp(-Gamma T), the turnover alone; the bleached state's stability and whether the
uniform start reaches it).
"""

import os
from dataclasses import replace
from typing import Any

import numpy as np
from mpi4py import MPI

from dolfinx_halo.case import Case
from dolfinx_halo.convergence import richardson
from dolfinx_halo.io.files import write_csv
from dolfinx_halo.parameters import Parameters
from dolfinx_halo.studies.family import Variant, publish_verdict, run_family
from dolfinx_halo.studies.frap import half_time, recovery

SCENE = Case(geometry="sphere", params=Parameters(alpha=0.1, Gamma=2.5, V0=1.0, M=0.0, B=0.0, nu=1.0),
             cells=400, steady=True, cfl=16.0, tol=1e-6)
QUICK = {"cells": 100}

#: the bleached regions (droplet radii) and the times the recovery is written at (in 1 / lambda)
REGIONS = {"spot": (0.0, 0.25), "shell": (0.45, 0.6)}
TIMES = np.linspace(0.0, 2.0, 401)


def run(case, out, comm=MPI.COMM_WORLD, log=print) -> dict[str, Any]:
    levels = [case.cells * 2 ** k for k in range(3)]
    variants = [Variant(f"steady_{n}", replace(case, cells=n)) for n in levels]
    rows, profiles = run_family(variants, out, comm, log)
    verdict = None
    if comm.rank == 0:
        d, G = 3, case.params.Gamma
        if not all(r["steady"] for r in rows):
            verdict = {"steady": False, "status": [r["status"] for r in rows]}
            return publish_verdict(out, verdict, comm)
        states = [profiles[v.label] for v in variants]
        fine = states[-1]
        columns: dict[str, np.ndarray] = {"T": TIMES, "turnover_only": 1.0 - np.exp(-G * TIMES)}
        verdict = {"steady": True, "cells": levels, "Gamma": G, "regions": {},
                   # the bleached state: certified on every level; the finest's stability and start
                   "stable": rows[-1]["stable"], "reached_from_start": rows[-1]["reached_from_start"]}
        for name, region in REGIONS.items():
            curves = [recovery(p["r"], p["A"], p["r"], p["V"], d, G, region, TIMES) for p in states]
            halves = [half_time(p["r"], p["A"], p["r"], p["V"], d, G, region, TIMES[-1]) for p in states]
            limit, order = richardson(halves, 2) if None not in halves else (None, None)
            inward = bool(np.all(fine["V"][(fine["r"] > 0) & (fine["r"] <= region[1])] < 0))
            columns[name] = curves[-1]
            verdict["regions"][name] = {
                "R": list(region), "inward_throughout": inward, "half_times": halves,
                "half_time": halves[-1], "half_time_error": _diff(halves[-1], halves[-2]),
                "half_time_limit": limit, "half_time_order": order,
                "space_error": float(np.max(np.abs(curves[-1] - curves[-2]))),
                "off_turnover_only": float(np.max(np.abs(curves[-1] - columns["turnover_only"])))}
        verdict["turnover_half_time"] = float(np.log(2.0) / G)
        write_csv(os.path.join(out, "frap.csv"), columns, MPI.COMM_SELF)
        _plot(columns, verdict, os.path.join(out, "frap.png"))
    return publish_verdict(out, verdict, comm)


def _diff(a, b) -> float | None:
    return None if a is None or b is None else abs(a - b)


def _plot(columns, verdict, path) -> None:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4), constrained_layout=True)
    ax.plot(columns["T"], columns["turnover_only"], "k:", label="1 - exp(-Gamma T): turnover alone")
    for name, facts in verdict["regions"].items():
        R1, R2 = facts["R"]
        ax.plot(columns["T"], columns[name], label=f"{name}, {R1:g} < R < {R2:g}")
    ax.set_xlabel("T (1 / lambda)")
    ax.set_ylabel("recovery F (0 after the bleach, 1 before)")
    ax.set_title(f"FRAP of the steady halo, Gamma = {verdict['Gamma']:g}")
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def summary_in_words(summary) -> str:
    if not summary.get("steady"):
        return f"no steady state to bleach ({', '.join(summary.get('status', []))})"
    parts = []
    for name, f in summary["regions"].items():
        t = f["half_time"]
        err = f["half_time_error"] or 0.0
        order = f", order {f['half_time_order']:.1f} over the cells" if f.get("half_time_order") else ""
        parts.append(f"{name} half-recovered at T = {t:.6f} +- {err:.1e}{order}" if t is not None
                     else f"{name} not half-recovered")
    start = {True: "the uniform start reaches it", False: "the uniform start does NOT reach it"}.get(
        summary.get("reached_from_start"), "whether the uniform start reaches it is not known")
    stable = {True: "linearly stable", False: "UNSTABLE"}.get(summary.get("stable"), "stability not computed")
    return (f"{'; '.join(parts)} (the turnover alone: ln 2 / Gamma = "
            f"{summary['turnover_half_time']:.4f}); the bleached halo: {stable}, {start}")
