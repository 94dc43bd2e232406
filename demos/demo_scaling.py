"""demo_scaling: supplement Fig. 1, robustness to G ~ A^nu, the relaxation law, dimension and e_b.

From the halo parameters (alpha = 0.1, Gamma = 2.5, V0 = 1, M = B = 0) in the
sphere: nu = 0, 1, 7/5, 11/5, 5/2 (nu = 0, a modulus independent of density,
should give no halo); the quadratic strain relaxation law; the strip (d = 1),
at V0 = 1 and at V0 = 3 (the sphere's V0 / (Gamma / d));
and the boundary strain e_b = 0.1 and 10 (the paper: negligible effect on the
flow and on the shape of A). Writes one run folder per variant, table.json,
verdict.json (location of the maximum for each; for e_b, the largest change of
V / V0 and of A / max A against e_b = 1) and scaling.png.
"""

import os
from dataclasses import replace
from typing import Any

import numpy as np
from mpi4py import MPI

from dolfinx_halo.case import Case
from dolfinx_halo.parameters import Parameters
from dolfinx_halo.studies.family import Variant, publish_verdict, run_family, with_params

SCENE = Case(geometry="sphere", params=Parameters(alpha=0.1, Gamma=2.5, V0=1.0, M=0.0, B=0.0, nu=1.0),
             cells=400, steady=True, cfl=16.0, tol=1e-6)
QUICK = {"cells": 100}

NUS = (0.0, 1.0, 7 / 5, 11 / 5, 5 / 2)
E_B = (0.1, 10.0)


def variants(case) -> list[Variant]:
    out = [with_params(case, f"nu{nu:.3g}", nu=nu) for nu in NUS]
    out.append(with_params(case, "quadratic", relaxation="quadratic"))
    out.append(Variant("strip", replace(case, geometry="strip")))
    # the same V0 / (Gamma / d) as the sphere's 1.2: the strip's alpha = 0 boundary is V0 = Gamma
    out.append(Variant("strip_V0_3", replace(case, geometry="strip", params=replace(case.params, V0=3.0))))
    out += [with_params(case, f"e_b{e:g}", e_b=e) for e in E_B]
    return out


def run(case, out, comm=MPI.COMM_WORLD, log=print) -> dict[str, Any]:
    rows, profiles = run_family(variants(case), out, comm, log)
    verdict = None
    if comm.rank == 0:
        from dolfinx_halo.io.plotting import plot_family

        verdict = {r["label"]: {k: r.get(k) for k in ("location", "peak_r", "peak_A", "steady")} for r in rows}
        ref = profiles["nu1"]
        for e in E_B:
            p = profiles[f"e_b{e:g}"]
            verdict[f"e_b{e:g}"]["max_change_V_over_V0"] = float(np.max(abs(p["V"] - ref["V"])) / case.params.V0)
            verdict[f"e_b{e:g}"]["max_change_A_shape"] = float(np.max(abs(p["A"] / p["A"].max()
                                                                            - ref["A"] / ref["A"].max())))
        shapes = {k: {**p, "A_shape": p["A"] / p["A"].max()} for k, p in profiles.items()}
        plot_family(shapes, [("A_shape", "A / max A"), ("V", "radial velocity V (< 0 inward)")],
                    os.path.join(out, "scaling.png"), "Supplement Fig. 1: nu, relaxation law, strip, e_b")
    return publish_verdict(out, verdict, comm)
