"""demo_merge: two steady halos side by side in the unit square merge into one (Fig. 6).

The steady halo of a square of edge 1/2 by Newton (alpha = 0.1, Gamma = 2.5,
V0 = 1, M = B = 0, nu = 1; computed once, then from the user cache); two
copies of it on [0, 1/2] x [1/4, 3/4] and [1/2, 1] x [1/4, 3/4], the boundary
state A = 1, e = e_b elsewhere; adaptive BDF2 of the coupled system; the
merged steady state by Newton from where the run ends. The state keeps the two
mirror symmetries, so the scene computes the quarter [1/2, 1]^2 (--geometry
square: the whole square, e.g. to see a symmetry-breaking instability).

The answer, each on three resolutions extrapolated (dolfinx_halo.studies.merge):
merge_time, when A has relaxed to within 5 % (L1) of the merged halo, with its
error bar (space, from the observed order; time, from the same run at 10 x
rtol), and ridge_merge_time, when the middle ridge between the two halos'
empty centres falls below 2 % of the largest A on the midline, on meshes
graded toward the centre. --cells is the coarsest resolution (the families:
cells, 2 cells, 4 cells; graded from cells). Writes summary.json, the finest
run's fields, frames A_T*.png (the whole square) and steady/, and runs/ (the
other runs).

--geometry disk / ball: the merge in the unit disk / ball, two copies of the
steady halo of the droplet of radius 1/2 (its radial reduction) centred at
(-1/2, 0) and (1/2, 0); computed on the exact reduction of that state (the
disk's quarter; the ball's meridian quarter, axisymmetric about the line
through both centres), families from 32 (disk) and 24 (ball) cells per radius.
"""

from typing import Any

from mpi4py import MPI

from dolfinx_halo.studies.merge import MERGE_CASE, QUICK_MERGE, merge_scene
from dolfinx_halo.studies.merge import merge_in_words as summary_in_words  # noqa: F401 (the scene's sentence)
from dolfinx_halo.studies.merge import round_overrides as overrides  # noqa: F401 (--geometry disk, ball)

SCENE = MERGE_CASE
QUICK = QUICK_MERGE


def run(case, out, comm=MPI.COMM_WORLD, log=print) -> dict[str, Any]:
    return merge_scene(case, out, comm, log)
