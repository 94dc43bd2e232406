"""demo_halo: the halo in a spherical droplet, run to steady state.

alpha = 0.1, Gamma = 2.5, V0 = 1, M = B = 0, nu = 1 (the paper's halo
parameters, Fig. 6 in 2D): assembly beats disassembly and Gamma > 1, so the
density peaks on an interior shell. Writes the usual run files and
profile.png (A, e and V against R).
"""

from dolfinx_halo.case import Case
from dolfinx_halo.parameters import Parameters

SCENE = Case(
    geometry="sphere",
    params=Parameters(alpha=0.1, Gamma=2.5, V0=1.0, M=0.0, B=0.0, nu=1.0),
    cells=400,
    steady=True,
    cfl=16.0,  # pseudo-time: radial runs at these parameters were measured stable up to 64
    tol=1e-6,
)

#: the resolution for quick checks (tests, demo_all)
QUICK = {"cells": 100}
