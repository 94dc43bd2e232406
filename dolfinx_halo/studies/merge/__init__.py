"""The merge of two halos (the paper's Fig. 6; the scene demo_merge), measured so
that its answer is the model's and not the mesh's.

Two copies of the steady halo of a square of edge 1/2 side by side in the unit
square merge into one. The merge is measured two ways (definitions:
:mod:`.observables`), each on a family of three resolutions whose Richardson
extrapolation gives the value and the space part of its error bar:

* merge_time, the relaxation time (the first T at which A is within 5 % of the
  merged steady state in L1), on uniform meshes of cells, 2 cells and 4 cells;
  the time part of its bar from the middle one again at RTOL_FACTOR x rtol;
* ridge_merge_time, the centre event (the middle ridge between the two halos'
  zero-density centres falling below 2 % of the largest A on the line), on
  meshes graded toward the centre by :func:`dolfinx_halo.driver.refinement.graded`
  (the cells where the merged state varies by more than THETA of itself refined,
  level after level): CENTRE_LEVELS consecutive levels ending at the level
  whose smallest cell is near CENTRE_H_MIN. On uniform meshes this event, and
  the paper's plain ridge count (which falls when the two zeros come within a
  cell of each other), move like ln(1/h): README, "The merge time".

The runs of the families are independent: they are dealt to groups of MPI
ranks, the longest first. The finest relaxation run writes the scene's own
files (fields, frames, steady/).
"""

from typing import Any

from ...case import Case
from ...parameters import Parameters
from .droplets import RTOL_FACTOR, round_overrides, rtol_factor, time_bar_scale  # noqa: F401
from .families import CENTRE_LEVELS, FRAMES, RESOLUTIONS, family  # noqa: F401
from .run import merge_run, small_case, small_state  # noqa: F401
from .scene import SCALING, merge_scene  # noqa: F401
from .summary import merge_in_words, summarize_families  # noqa: F401

MERGE_CASE = Case(
    geometry="quarter_square",  # the merge is mirror-symmetric: a quarter of the work (--geometry square: all of it)
    params=Parameters(alpha=0.1, Gamma=2.5, V0=1.0, M=0.0, B=0.0, nu=1.0),
    cells=32,  # the coarsest of the families: cells per unit length, a multiple of 4
    T=6.0,  # past the relaxation time, so that Newton from the end finds the merged state
    rtol=1e-4,  # adaptive BDF2 of the coupled system
    output_interval=0.25,
)
QUICK_MERGE: dict[str, Any] = {"cells": 16}
