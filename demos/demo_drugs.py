"""demo_drugs: cytochalasin (V0 lowered) and phalloidin (Gamma lowered) from the halo point (iii).

From Fig. 3's point (iii) as placed in demo_phase (alpha = 0.1, Gamma = 2.5,
V0 = 2.5, M = B = 0, nu = 1; a halo), V0 or Gamma is multiplied by a reduction
factor f = 1, 0.8, 0.6, 0.4, 0.3, 0.2, each run to a certified steady state in
the sphere. Writes drugs.csv (f, peak position and height for each drug),
verdict.json (does the peak move toward the centre; the factor at which it
reaches the centre or the edge) and drugs.png (peak R against f).
"""

import os
from dataclasses import replace

import numpy as np
from mpi4py import MPI

from dolfinx_halo.output import write_csv, write_json
from dolfinx_halo.parameters import Parameters
from dolfinx_halo.simulation import Case
from dolfinx_halo.sweep import sweep

SCENE = Case(geometry="sphere", params=Parameters(alpha=0.1, Gamma=2.5, V0=2.5, M=0.0, B=0.0, nu=1.0),
             cells=200, steady=True, cfl=16.0, tol=1e-6, T_max=200.0)
QUICK = {"cells": 60}

FACTORS = (1.0, 0.8, 0.6, 0.4, 0.3, 0.2)
DRUGS = {"cytochalasin": "V0", "phalloidin": "Gamma"}


def run(case, out, comm=MPI.COMM_WORLD, log=print):
    if comm.rank == 0:
        os.makedirs(out, exist_ok=True)
    p = case.params
    points = [replace(p, **{name: getattr(p, name) * f}) for name in DRUGS.values() for f in FACTORS]
    results = sweep(case.geometry_object(), case.cells, points, comm=comm, cfl=case.cfl, tol=case.tol,
                    T_max=case.T_max)
    n = len(FACTORS)
    columns = {"factor": np.array(FACTORS)}
    verdict = {"start": {k: getattr(p, k) for k in ("alpha", "Gamma", "V0")}, "cells": case.cells}
    for k, drug in enumerate(DRUGS):
        part = results[k * n:(k + 1) * n]
        columns[f"{drug}_peak_r"] = np.array([r.peak_r for r in part])
        columns[f"{drug}_peak_A"] = np.array([r.peak_A for r in part])
        columns[f"{drug}_steady"] = np.array([float(r.steady) for r in part])
        verdict[drug] = {
            "locations": [r.location for r in part],
            "peak_r": [r.peak_r for r in part],
            "moves_inward_first": bool(part[1].peak_r < part[0].peak_r),
            "factor_at_centre": next((f for f, r in zip(FACTORS, part) if r.location == "centre"), None),
            "factor_at_edge": next((f for f, r in zip(FACTORS, part) if r.location == "edge"), None),
        }
        log(f"{drug}: " + ", ".join(f"f={f:g}: {r.location} {r.peak_r:.2f}" for f, r in zip(FACTORS, part)))
    write_csv(os.path.join(out, "drugs.csv"), columns, comm)
    write_json(os.path.join(out, "verdict.json"), verdict, comm)
    if comm.rank == 0:
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(5.5, 4), constrained_layout=True)
        for drug, name in DRUGS.items():
            steady = columns[f"{drug}_steady"] > 0
            ax.plot(np.array(FACTORS)[steady], columns[f"{drug}_peak_r"][steady], "o-",
                    label=f"{drug} ({name} x f)")
        ax.invert_xaxis()
        ax.set_xlabel("reduction factor f")
        ax.set_ylabel("R of the maximum of A (0: centre, 1: edge)")
        ax.set_ylim(-0.05, 1.05)
        ax.set_title(f"drugs from (iii): alpha={p.alpha:g}, Gamma={p.Gamma:g}, V0={p.V0:g}")
        ax.legend()
        fig.savefig(os.path.join(out, "drugs.png"), dpi=110)
        plt.close(fig)
    comm.barrier()
    return verdict
