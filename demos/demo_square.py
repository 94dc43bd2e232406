"""demo_square: the paper's Fig. 6 steady state, a halo in the unit square.

alpha = 0.1, Gamma = 2.5, V0 = 1, M = B = 0, nu = 1 on [0,1]^2 with the boundary
velocity of magnitude V0 pointing to the centre (the supplement's Eq. 33 read as
'radially inward'). The steady density has a closed ridge inside the square
(fourfold symmetric, an artefact of the square). Writes the run files, the A
image A_T*.png at the start and the end, and profile.csv along the ray y = 1/2,
x > 1/2.
"""

from dolfinx_halo.case import Case
from dolfinx_halo.parameters import Parameters

SCENE = Case(
    geometry="square",
    params=Parameters(alpha=0.1, Gamma=2.5, V0=1.0, M=0.0, B=0.0, nu=1.0),
    cells=64,
    steady=True,
    tol=1e-6,
)

QUICK = {"cells": 24}
