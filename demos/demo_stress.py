"""demo_stress: Fig. 4, viscous, elastic and total stress against R for Gamma below, near and above 1.

alpha = 0.1, V0 = 1, M = B = 0, nu = 1 in the sphere, Gamma = 0.4 (viii),
1 (vii), 2.5 (vi). The stresses are the radial-balance ones: viscous
(2 eta + eta') div V, elastic alpha A^nu (1 - e), total = their sum (+ M A),
which force balance keeps constant. Writes one run folder per Gamma (the
stresses are columns of profile.csv), table.json, verdict.json (spread of the
total stress relative to the largest stress, for R > 0.05; the domain
switch, where the elastic stress changes fastest; the elastic share of the
stress inside it; the peak of A) and stress.png (dashed: the switch).
"""

import os
from typing import Any

import numpy as np
from mpi4py import MPI

from dolfinx_halo.case import Case
from dolfinx_halo.parameters import Parameters
from dolfinx_halo.studies.family import publish_verdict, run_family, with_params

SCENE = Case(geometry="sphere", params=Parameters(alpha=0.1, V0=1.0, M=0.0, B=0.0, nu=1.0), cells=400,
             steady=True, cfl=16.0, tol=1e-6)
QUICK = {"cells": 100}

GAMMAS = {"viii": 0.4, "vii": 1.0, "vi": 2.5}


def stress_facts(profile, r_min=0.05) -> dict[str, float]:
    """Spread of the total stress over R > r_min relative to the largest
    stress magnitude; the domain switch (the radius over R > r_min where the
    elastic stress changes fastest, from ~0 at the edge to its inner plateau);
    and the elastic share of the stress inside the switch."""
    r = profile["r"]
    keep = r > r_min
    total = profile["sigma_total"][keep]
    elastic, viscous = profile["sigma_elastic"][keep], profile["sigma_viscous"][keep]
    scale = max(np.max(abs(viscous)), np.max(abs(elastic)))
    switch = float(r[keep][np.argmax(abs(np.gradient(elastic, r[keep])))])
    inner = r[keep] < switch
    share = float(np.mean(abs(elastic[inner]) / (abs(elastic[inner]) + abs(viscous[inner])))) if inner.any() else 0.0
    return {"total_spread_relative": float((total.max() - total.min()) / scale), "switch_r": switch,
            "elastic_share_inside": share}


def run(case, out, comm=MPI.COMM_WORLD, log=print) -> dict[str, Any]:
    variants = [with_params(case, f"{label}_Gamma{G:g}", Gamma=G) for label, G in GAMMAS.items()]
    rows, profiles = run_family(variants, out, comm, log)
    verdict = None
    if comm.rank == 0:
        import matplotlib.pyplot as plt

        verdict = {}
        fig, axes = plt.subplots(2, len(rows), figsize=(4.4 * len(rows), 6.4), constrained_layout=True)
        for k, row in enumerate(rows):
            p = profiles[row["label"]]
            verdict[row["label"]] = {**stress_facts(p), "peak_r": row["peak_r"], "location": row["location"],
                                     "steady": row["steady"]}
            ax = axes[0][k]
            ax.plot(p["r"], p["sigma_viscous"], color="tab:orange", label="viscous")
            ax.plot(p["r"], p["sigma_elastic"], color="tab:green", label="elastic")
            ax.plot(p["r"], p["sigma_total"], color="k", label="total")
            ax.set_title(f"({row['label'].split('_')[0]}) Gamma = {row['Gamma']:g}")
            ax.set_ylabel("stress / (eta lambda)")
            ax.legend(fontsize=8)
            axes[1][k].plot(p["r"], p["A"], color="tab:red")
            axes[1][k].axvline(verdict[row["label"]]["switch_r"], color="0.5", ls="--", lw=1)
            axes[1][k].set_ylabel("F-actin density A")
            for ax in axes[:, k]:
                ax.set_xlim(0, 1)
                ax.set_xlabel("R")
        fig.suptitle(f"Fig. 4: alpha = {case.params.alpha:g}, V0 = {case.params.V0:g}; dashed: elastic/viscous switch")
        fig.savefig(os.path.join(out, "stress.png"), dpi=110)
        plt.close(fig)
    return publish_verdict(out, verdict, comm)
