"""demo_drugs: cytochalasin (V0 lowered) and phalloidin (Gamma lowered) from the halo point (iii).

From Fig. 3's point (iii) as placed in demo_phase (alpha = 0.1, Gamma = 2.5,
V0 = 2.5, M = B = 0, nu = 1; a halo), V0 or Gamma is multiplied by a reduction
factor f = 1, 0.8, 0.6, 0.4, 0.3, 0.2, each run to a certified steady state in
the sphere. Writes one run folder per drug and factor (fields.xdmf,
profile.csv, summary.json), drugs.csv (f, peak position and height for each
drug), verdict.json (does the peak move toward the centre; the factor at
which it reaches the centre or the edge; for each panel whether the uniform
start settles to its steady state, reached_from_start, or what it does instead)
and drugs.png (peak R against f, and the profiles of A).
"""

import os
from typing import Any

import numpy as np
from mpi4py import MPI

from dolfinx_halo.case import Case
from dolfinx_halo.parameters import Parameters
from dolfinx_halo.io.files import write_csv
from dolfinx_halo.studies.family import publish_verdict, run_family, with_params

SCENE = Case(geometry="sphere", params=Parameters(alpha=0.1, Gamma=2.5, V0=2.5, M=0.0, B=0.0, nu=1.0),
             cells=200, steady=True, cfl=16.0, tol=1e-6, T_max=200.0)
QUICK = {"cells": 60}

FACTORS = (1.0, 0.8, 0.6, 0.4, 0.3, 0.2)
DRUGS = {"cytochalasin": "V0", "phalloidin": "Gamma"}


def run(case, out, comm=MPI.COMM_WORLD, log=print) -> dict[str, Any]:
    p = case.params
    variants = [with_params(case, f"{drug}_f{f:g}", **{name: getattr(p, name) * f})
                for drug, name in DRUGS.items() for f in FACTORS]
    rows, profiles = run_family(variants, out, comm, log)
    verdict = None
    if comm.rank == 0:
        import matplotlib.pyplot as plt

        n = len(FACTORS)
        columns = {"factor": np.array(FACTORS)}
        verdict = {"start": {k: getattr(p, k) for k in ("alpha", "Gamma", "V0")}, "cells": case.cells}
        fig, axes = plt.subplots(1, 3, figsize=(14, 4), constrained_layout=True)
        for k, (drug, name) in enumerate(DRUGS.items()):
            part = rows[k * n:(k + 1) * n]
            for key in ("peak_r", "peak_A"):
                columns[f"{drug}_{key}"] = np.array([r[key] for r in part])
            columns[f"{drug}_steady"] = np.array([float(r["steady"]) for r in part])
            verdict[drug] = {
                "locations": [r["location"] for r in part],
                "peak_r": [r["peak_r"] for r in part],
                "moves_inward_first": bool(part[1]["peak_r"] < part[0]["peak_r"]),
                "factor_at_centre": next((f for f, r in zip(FACTORS, part) if r["location"] == "centre"), None),
                "factor_at_edge": next((f for f, r in zip(FACTORS, part) if r["location"] == "edge"), None),
                # does the uniform start (the paper's) settle to each panel's steady state, or collapse
                "reached_from_start": [r["reached_from_start"] for r in part],
                "start": [r["start"] for r in part],
            }
            steady = columns[f"{drug}_steady"] > 0
            axes[0].plot(np.array(FACTORS)[steady], columns[f"{drug}_peak_r"][steady], "o-",
                         label=f"{drug} ({name} x f)")
            for f, r in zip(FACTORS, part):
                prof = profiles[r["label"]]
                axes[k + 1].plot(prof["r"], prof["A"] / prof["A"].max(), label=f"f = {f:g}")
            axes[k + 1].set_title(f"{drug}: A / max A")
            axes[k + 1].set_xlabel("R")
            axes[k + 1].legend(fontsize=7)
        axes[0].invert_xaxis()
        axes[0].set_xlabel("reduction factor f")
        axes[0].set_ylabel("R of the maximum of A (0: centre, 1: edge)")
        axes[0].set_ylim(-0.05, 1.05)
        axes[0].set_title(f"from (iii): alpha={p.alpha:g}, Gamma={p.Gamma:g}, V0={p.V0:g}")
        axes[0].legend()
        fig.savefig(os.path.join(out, "drugs.png"), dpi=110)
        plt.close(fig)
        write_csv(os.path.join(out, "drugs.csv"), columns, MPI.COMM_SELF)
    return publish_verdict(out, verdict, comm)
