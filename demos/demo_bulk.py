"""demo_bulk: Fig. 5B, distributed (bulk) assembly B > 0 flattens the density profile.

At Fig. 2B's parameters (alpha = 0.01, Gamma = 10, V0 = 1.5, M = 1, nu = 1) in
the sphere, B = 0, 0.5, 1, 2, 5 (Scar-WA; the caption's B = 1 among them). Flatness: the relative variation
(max A - min A) / mean A over R in [0, 1]. Writes one run folder per B,
table.json, verdict.json and bulk.png (A / mean A and V against R).
"""

import os
from typing import Any

import numpy as np
from mpi4py import MPI

from dolfinx_halo.case import Case
from dolfinx_halo.parameters import Parameters
from dolfinx_halo.studies.family import publish_verdict, run_family, with_params

SCENE = Case(geometry="sphere", params=Parameters(alpha=0.01, Gamma=10.0, V0=1.5, M=1.0, nu=1.0), cells=400,
             steady=True, cfl=16.0, tol=1e-6)
QUICK = {"cells": 100}

BULK = (0.0, 0.5, 1.0, 2.0, 5.0)


def run(case, out, comm=MPI.COMM_WORLD, log=print) -> dict[str, Any]:
    rows, profiles = run_family([with_params(case, f"B{B:g}", B=B) for B in BULK], out, comm, log)
    verdict = None
    if comm.rank == 0:
        from dolfinx_halo.io.plotting import plot_family

        verdict = {}
        scaled = {}
        for row in rows:
            A = profiles[row["label"]]["A"]
            verdict[row["label"]] = {"B": row["B"], "steady": row["steady"], "location": row["location"],
                                     "mean_A": row["mean_A"], "variation": float((A.max() - A.min()) / row["mean_A"])}
            scaled[f"B = {row['B']:g}"] = {**profiles[row["label"]], "A_rel": A / row["mean_A"]}
        variation = [verdict[r["label"]]["variation"] for r in rows]
        verdict["flattens"] = bool(np.all(np.diff(variation) < 0))
        plot_family(scaled, [("A_rel", "A / mean A"), ("V", "radial velocity V (< 0 inward)")],
                    os.path.join(out, "bulk.png"), "Fig. 5B: bulk assembly B")
    return publish_verdict(out, verdict, comm)
