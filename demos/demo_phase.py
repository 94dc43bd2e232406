"""demo_phase: Fig. 3, where the maximum of A lies over (Gamma, V0), in the sphere.

For alpha = 0 (Fig. 3A) and two alpha > 0 (Fig. 3B, C), M = B = 0, nu = 1, a
log-spaced grid of Gamma and V0; each point is run from the uniform state to a
certified steady state (dolfinx_halo.driver.strategies.pseudo_time: mean rates below tol, then
confirmed by a short check step) and classified by the location of the largest
nodal value of A: centre (R = 0), interior shell, or edge (R = 1). Points not
certified by T_max / min(1, Gamma) or within MAX_STEPS steps are grey. The
points are dealt to the MPI ranks, one COMM_SELF model each. The exact
alpha = 0 boundary V0 = Gamma/3 (A ~ R^(Gamma/V0 - 3)), the paper's
'V0 = 3 Gamma' and 'Gamma = 1', and each panel's boundaries traced as curves
(pseudo-arclength continuation: the `boundaries` command, into
boundaries_alpha_A/) are overlaid.

Writes phase.csv (one row a point), summary.json (counts per panel, agreement
with the exact alpha = 0 rule) and phase.png (one panel per alpha, the points
(i)-(viii) of the figure marked).
"""

from typing import Any

import numpy as np

from dolfinx_halo.case import Case
from dolfinx_halo.parameters import Parameters
from dolfinx_halo.studies.phase import run_phase

#: the uniform mesh: the phase diagram classifies where the maximum lies, and the graded mesh
#: (the steady default) took 161 s for it on 2 ranks against 28 s (docs/numerics.md, "Singular centres")
SCENE = Case(geometry="sphere", params=Parameters(alpha=0.0, M=0.0, B=0.0, nu=1.0),
             cells=40, mesh="uniform", steady=True, cfl=16.0, tol=1e-6, T_max=200.0)

ALPHAS = (0.0, 0.1, 1.0)
GAMMA = np.geomspace(0.1, 10.0, 30)
V0 = np.geomspace(0.03, 3.0, 30)

#: the marked points of Fig. 3 (our placement: the figure's axes are not in the
#: text): (label, alpha, Gamma, V0)
POINTS = (
    ("i", 0.0, 0.5, 1.0),     # alpha = 0, V0 > Gamma/3: rises toward the centre
    ("ii", 0.0, 5.0, 0.5),    # alpha = 0, V0 < Gamma/3: decays toward the centre
    ("iii", 0.1, 2.5, 2.5),   # halo (V0 > Gamma/3, Gamma > 1)
    ("iv", 0.1, 0.5, 2.5),    # (iii) with Gamma lowered (phalloidin)
    ("v", 0.1, 2.5, 1.5),     # (iii) with V0 lowered (cytochalasin)
    ("vi", 0.1, 2.5, 1.0),    # Fig. 4: Gamma > 1
    ("vii", 0.1, 1.0, 1.0),   # Fig. 4: Gamma ~ 1
    ("viii", 0.1, 0.4, 1.0),  # Fig. 4: Gamma < 1
)

QUICK = {"cells": 30}
#: the traced boundaries (dolfinx_halo.studies.boundaries) drawn over the grid: their graded
#: mesh's cells (the test functions from these and twice as many), full and quick
BOUNDARY_CELLS, QUICK_BOUNDARY_CELLS = 200, 50
QUICK_GRID = {"GAMMA": np.geomspace(0.1, 10.0, 8), "V0": np.geomspace(0.03, 3.0, 8)}
#: give a point up (grey) after this many pseudo-time steps
MAX_STEPS, QUICK_MAX_STEPS = 10_000, 2_000


def run(case, out, comm=None, log=print, quick=False) -> dict[str, Any]:
    grid = QUICK_GRID if quick else {"GAMMA": GAMMA, "V0": V0}
    return run_phase(case, out, ALPHAS, grid["GAMMA"], grid["V0"], POINTS, comm=comm, log=log,
                     max_steps=QUICK_MAX_STEPS if quick else MAX_STEPS,
                     boundary_cells=QUICK_BOUNDARY_CELLS if quick else BOUNDARY_CELLS)
