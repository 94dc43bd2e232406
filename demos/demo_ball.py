"""demo_ball: the 3D ball at the demo_halo parameters against the sphere reduction.

alpha = 0.1, Gamma = 2.5, V0 = 1, M = B = 0, nu = 1 on the unit ball (graded gmsh
mesh, boundary velocity -V0 n), run to steady state; then the same parameters
in the radial sphere reduction at 400 cells. The ball's peak is the maximum of
the spherical mean of A (Geometry.peak); the largest node value is reported
beside it (measured convergence in docs/validation.md). Writes the ball's run files,
sphere/ (the reduction's), comparison.json (peak position and height of both,
and their differences) and profile.png with both profiles of A along the radius.
"""

import os
from typing import Any

import numpy as np
from mpi4py import MPI

from dolfinx_halo.case import Case
from dolfinx_halo.parameters import Parameters
from dolfinx_halo.simulation import run as run_case
from dolfinx_halo.io.files import write_json

SCENE = Case(
    geometry="ball",
    params=Parameters(alpha=0.1, Gamma=2.5, V0=1.0, M=0.0, B=0.0, nu=1.0),
    cells=12,  # h = 1/12, graded to 1/24 at the boundary and 1/48 at the centre; V in P1 (the 3D default)
    steady=True,
    tol=5e-7,  # the rates at which the steady residual passes its check (1e-5) up to 12 cells
    cfl=8.0,  # pseudo-time steps twice the default: settled at 8 to 20 cells
)

QUICK = {"cells": 8}


def run(case, out, comm=MPI.COMM_WORLD, log=print) -> dict[str, Any]:
    ball_run = run_case(case, out, comm=comm, log=log)
    sphere_case = Case(geometry="sphere", params=case.params, cells=400, steady=True, tol=case.tol)
    sphere_run = run_case(sphere_case, os.path.join(out, "sphere"), comm=comm, log=log)
    ball, sphere = ball_run.summary, sphere_run.summary
    comparison = {
        "ball": {k: ball[k] for k in ("peak_r", "peak_A", "peak_node", "peak_definition", "centre_A", "cells", "dofs",
                                        "steady", "status", "failed_checks", "found")},
        "sphere": {k: sphere[k] for k in ("peak_r", "peak_A", "centre_A", "cells", "dofs", "steady", "status",
                                          "failed_checks", "found")},
        "peak_r_difference": ball["peak_r"] - sphere["peak_r"],
        "peak_A_difference": ball["peak_A"] - sphere["peak_A"],
        "peak_A_relative_difference": (ball["peak_A"] - sphere["peak_A"]) / sphere["peak_A"],
    }
    if comm.rank == 0:
        a, b = ball_run.profile, sphere_run.profile
        comparison["profile_A_max_difference"] = float(np.max(np.abs(a["A"] - np.interp(a["r"], b["r"], b["A"]))))
        from dolfinx_halo.io.plotting import plt

        fig, ax = plt.subplots(figsize=(6, 4), constrained_layout=True)
        ax.plot(b["r"], b["A"], label=f"sphere reduction, {sphere['cells']} cells")
        ax.plot(a["r"], a["A"], "o", ms=3, label=f"3D ball, h = 1/{case.cells}, along +x")
        ax.set_xlabel("R")
        ax.set_ylabel("A")
        ax.legend()
        fig.savefig(os.path.join(out, "profile.png"), dpi=120)
        plt.close(fig)
    comparison = comm.bcast(comparison, root=0)
    write_json(os.path.join(out, "comparison.json"), comparison, comm)
    log(f"demo_ball: peak at R = {ball['peak_r']:.3f} (sphere {sphere['peak_r']:.3f}), "
        f"A = {ball['peak_A']:.3f} (sphere {sphere['peak_A']:.3f})")
    ball.update(comparison=comparison)
    return ball
