"""Phase boundaries in (Gamma, V0) traced as curves.

A radial steady state's class comes from two test functions, each a smooth
function of the state:

* centre:  g_c = 1 - d kappa / Gamma, kappa = -dV/dR at the centre. Near the
  stagnation point A ~ r^p with p = Gamma / kappa - d (dolfinx_halo.centre):
  g_c < 0 (p < 0) is a singular density maximum at the centre; with B = 0 and
  p > 0, A(0) = 0 and the maximum is off the centre.
* edge:    g_e = dA/dR at R = 1 (A(1) = 1), from the quartic through the last
  five nodes: g_e > 0 is the maximum at the edge.

Both are Richardson-extrapolated from N and 2N cells. class = centre if g_c < 0,
else edge if g_e > 0, else shell. A third, growth: the leading growth rate
(dolfinx_halo.solvers.stability), zero at a fold or a Hopf point, used only where
N and 2N cells agree on it. Each boundary is
the zero set of one test function, i.e. the solutions (w, Gamma, V0) of the
augmented system F(w; Gamma, V0) = 0, g(w) = 0, traced by pseudo-arclength
continuation in (ln Gamma, ln V0) (dolfinx_halo.studies.arclength); the state
w is eliminated by solving F = 0 by Newton (continued from the nearest state
found) at every parameter iterate. Curves start from roots found by bisection
along the lines of a coarse grid where a test function changes sign. Every
point is confirmed by two Newton solves at +-CONFIRM (relative) across the
curve, whose classes must differ; its state's facts (peak, leading growth
rate) are written with it.
"""

from .classes import SETTLED, TESTS, settled_value, side_class, state_class, test_functions  # noqa: F401
from .solver import Solver  # noqa: F401
from .study import BOX, GRID, convergence, run_boundaries  # noqa: F401
from .tracing import CONFIRM, H0, H_MAX, H_MIN, brackets, coarse_map, trace_boundary  # noqa: F401
