"""demo_profile: Fig. 2B, A and V against R in the sphere, caption parameters and halo parameters.

'caption': Gamma = 10, V0 = 1.5, alpha = 1e-2, M = 1, B = 1 (Fig. 2B's caption).
'halo': alpha = 0.1, Gamma = 2.5, V0 = 1, M = B = 0 (demo_halo, Fig. 6's).
'discussion': the Discussion's physical values (lambda = 0.1/s, gamma = 1/s,
eta = 1e3 Pa s, g = 10 Pa, r0 = 25 um, v0 = 250 nm/s; dolfinx_halo.units),
i.e. alpha = 0.1, Gamma = 10, V0 = 0.1. All run to a certified steady state;
the plot's top axis and title give micrometres and seconds for those scales. Writes one run folder per variant,
table.json, verdict.json (where the maximum of A lies for each) and
profile.png (A and V against R; V < 0 is inward).
"""

import os
from typing import Any

from mpi4py import MPI

from dolfinx_halo.case import Case
from dolfinx_halo.parameters import Parameters
from dolfinx_halo.studies.family import publish_verdict, run_family, with_params
from dolfinx_halo.units import DISCUSSION

SCENE = Case(geometry="sphere", params=Parameters(), cells=400, steady=True, cfl=16.0, tol=1e-6)
QUICK = {"cells": 100}

CAPTION = {"alpha": 0.01, "Gamma": 10.0, "V0": 1.5, "M": 1.0, "B": 1.0}
HALO = {"alpha": 0.1, "Gamma": 2.5, "V0": 1.0, "M": 0.0, "B": 0.0}


def run(case, out, comm=MPI.COMM_WORLD, log=print) -> dict[str, Any]:
    discussion = DISCUSSION.nondimensional().as_dict()
    variants = [with_params(case, "caption", **CAPTION), with_params(case, "halo", **HALO),
                with_params(case, "discussion", **discussion)]
    rows, profiles = run_family(variants, out, comm, log)
    verdict = None
    if comm.rank == 0:
        from dolfinx_halo.io.plotting import plot_family

        verdict = {r["label"]: {k: r[k] for k in ("location", "peak_r", "peak_A", "centre_A", "steady")}
                   for r in rows}
        verdict["caption_gives_halo"] = verdict["caption"]["location"] == "shell"
        plot_family(profiles, [("A", "F-actin density A"), ("V", "radial velocity V (< 0 inward)")],
                    os.path.join(out, "profile.png"), f"Fig. 2B: sphere, {case.cells} cells",
                    scales=DISCUSSION.scales())
    return publish_verdict(out, verdict, comm)
