"""demo_myosin: Fig. 5A, V against R for myosin contractility M = 0, 1, 2, 5, 10.

At the halo parameters (alpha = 0.1, Gamma = 2.5, V0 = 1, B = 0, nu = 1) in
the sphere: Fig. 5A has a shell to reverse the flow in, which Fig. 2B's
parameters do not give below M = 10 (see demo_profile). Reports the change of the flow speed (volume mean of |V|, and |V|
at R = 1/2) from M = 1 to M = 0 (blebbistatin; the paper: about one third),
and the smallest M whose flow is outward (V > 0) somewhere inside the shell
(the paper: above about 10). Each variant is solved by Newton (PTC from the
uniform state; last of all the time loop, then Newton from where it ends),
and each steady state found gets its linear stability: the verdict says for
every M whether a steady state was found, whether it is stable, and if none
was found, why (the time loop's outward flow over the last half of its steps
is outward_fraction_late). The flow counts as reversed when the final state
has V > 1e-3 somewhere or outward_fraction_late > 1/2. From M = 5 on, the peak
is a sharp ridge near the edge whose height is not mesh-converged (A = 11, 20,
27 at 60, 100, 200 cells), and which state is reached depends on round-off
at 60 cells, so the scene runs at 100 cells. Writes one run folder per M,
table.json, verdict.json and myosin.png (V and A against R, steady states
only).
"""

import os
from typing import Any

import numpy as np
from mpi4py import MPI

from dolfinx_halo.case import Case
from dolfinx_halo.parameters import Parameters
from dolfinx_halo.studies.family import publish_verdict, run_family, with_params

SCENE = Case(geometry="sphere", params=Parameters(alpha=0.1, Gamma=2.5, V0=1.0, B=0.0, nu=1.0), cells=100,
             steady=True, cfl=16.0, tol=1e-6, T_max=200.0, max_steps=20_000)
QUICK = {"cells": 60}

MYOSIN = (0.0, 1.0, 2.0, 5.0, 10.0)


class OutwardFlow:
    """Observer: the largest outward radial velocity max(V, 0) after every step
    (collective), to tell a persistent reversal from a passing one."""

    def __init__(self):
        self.history = []

    def __call__(self, model, state):
        if not state.final:
            local = float(model.V.x.array.max()) if model.V.x.array.size else 0.0
            self.history.append(max(model.comm.allreduce(local, op=MPI.MAX), 0.0))

    def late_fraction(self, threshold=1e-3) -> float:
        """Fraction of the last half of the steps with outward flow above threshold."""
        late = np.array(self.history[len(self.history) // 2:])
        return float(np.mean(late > threshold)) if late.size else 0.0


def flow_speed(profile, d=3) -> tuple[float, float]:
    """Volume mean of |V| over the unit ball of dimension d, and |V(1/2)|."""
    r, V = profile["r"], profile["V"]
    w = r ** (d - 1)
    return float(_trapezoid(abs(V) * w, r) / _trapezoid(w, r)), float(abs(np.interp(0.5, r, V)))


def _trapezoid(y, x):
    return float(np.sum((y[1:] + y[:-1]) * np.diff(x)) / 2)


def run(case, out, comm=MPI.COMM_WORLD, log=print) -> dict[str, Any]:
    variants = [with_params(case, f"M{M:g}", M=M) for M in MYOSIN]
    monitors = {v.label: OutwardFlow() for v in variants}
    rows, profiles = run_family(variants, out, comm, log, observers=lambda label: [monitors[label]])
    verdict = None
    if comm.rank == 0:
        from dolfinx_halo.io.plotting import plot_family

        verdict = {"variants": {}, "cells": case.cells}
        for row in rows:
            if row["label"] not in profiles:  # diverged
                verdict["variants"][row["label"]] = {"M": row["M"], "steady": False, "location": row["location"],
                                                     "error": row["error"], "reason": row["error"],
                                                     "status": "diverged",
                                                     "max_outward_V": float("nan")}
                continue
            mean, half = flow_speed(profiles[row["label"]])
            verdict["variants"][row["label"]] = {"M": row["M"], "steady": row["steady"], "location": row["location"],
                                                 "status": row["status"], "stable": row["stable"],
                                                 "max_growth": row["max_growth"],
                                                 "reason": "" if row["steady"] else row.get("message", ""),
                                                 "peak_r": row["peak_r"], "peak_A": row["peak_A"],
                                                 "mean_speed": mean, "speed_at_half": half,
                                                 "max_outward_V": row["max_outward_V"],
                                                 "outward_fraction_late": monitors[row["label"]].late_fraction()}
        v = verdict["variants"]
        verdict["speed_change_M1_to_M0"] = 1 - v["M0"]["mean_speed"] / v["M1"]["mean_speed"]
        verdict["speed_change_M1_to_M0_at_half"] = 1 - v["M0"]["speed_at_half"] / v["M1"]["speed_at_half"]
        reversed_ = [x["M"] for x in v.values() if x["max_outward_V"] > 1e-3 or x.get("outward_fraction_late", 0) > 0.5]
        verdict["first_M_with_outward_flow"] = min(reversed_) if reversed_ else None
        # only certified steady states are drawn: a run stopped at T_max is a snapshot of no state
        shown = {f"M = {r['M']:g}": profiles[r["label"]] for r in rows if r["steady"]}
        missing = ", ".join(f"M = {r['M']:g}" for r in rows if not r["steady"])
        plot_family(shown, [("V", "radial velocity V (< 0 inward)"), ("A", "F-actin density A")],
                    os.path.join(out, "myosin.png"), f"Fig. 5A: alpha = {case.params.alpha:g}, Gamma = "
                    f"{case.params.Gamma:g}, V0 = {case.params.V0:g}, {case.cells} cells"
                    + (f"; no steady state for {missing} (verdict.json)" if missing else ""))
    return publish_verdict(out, verdict, comm)
