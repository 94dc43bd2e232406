"""What a merge is measured by, from what a run records after every step (the
state A and its samples on the line through the two halo centres).

* relaxation time: the first T at which ||A(T) - A_inf||_1 / ||A_inf||_1 falls
  below RELAX_LEVEL, A_inf the merged steady state on the same mesh (L1: the
  mass of the difference; it converges monotonically in h);
* centre event: the first T at which A at the centre falls below CENTRE_LEVEL
  of the largest A on the line: the middle ridge between the two halos' centres
  losing its prominence (the two centres are exact zeros of A when B = 0: a
  zero of A is carried along its characteristic), the paper's ridge count with
  the zeros resolved;
* ridge count: the first T at which at most two ridges (maxima of prominence
  above 2 % of the range) remain on the line, the paper's rule as the mesh
  sees it: it falls when the two zeros come within a cell of each other, so
  it moves with the mesh (information only).

Each is located inside the step where it happens, on the quadratic through
the last three recorded states, by bisection to EVENT_TOL.
"""

from typing import Any, Callable

import numpy as np
from scipy.signal import find_peaks

RELAX_LEVEL = 0.05
CENTRE_LEVEL = 0.02
RIDGE_PROMINENCE = 0.02
EVENT_TOL = 1e-9


def interpolant(times, states) -> Callable[[float], Any]:
    """The quadratic (linear with two) through (times, states) as a function of t."""
    def at(t) -> Any:
        weights = [np.prod([(t - times[m]) / (times[j] - times[m]) for m in range(len(times)) if m != j])
                   for j in range(len(times))]
        return sum(w * s for w, s in zip(weights, states))
    return at


def first_crossing(times, states, below) -> float | None:
    """The first time at which ``below(state)`` becomes True, located inside its
    step on the interpolant of the three states around it; None if it never does
    (a state that starts below does not count)."""
    flags = [bool(below(s)) for s in states]
    k = next((i for i in range(1, len(flags)) if flags[i] and not flags[i - 1]), None)
    if k is None:
        return None
    idx = list(range(max(0, k - 2), k + 1))
    at = interpolant([times[i] for i in idx], [states[i] for i in idx])
    lo, hi = times[k - 1], times[k]
    while hi - lo > EVENT_TOL * max(1.0, hi):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if below(at(mid)) else (mid, hi)
    return hi


def relaxation_time(times, states, A_inf, l1, level=RELAX_LEVEL) -> float | None:
    """First T with ||A - A_inf||_1 / ||A_inf||_1 < level (states: owned dofs of A;
    ``l1(owned dofs)``: the L1 norm of that field, collective)."""
    size = l1(A_inf)
    return first_crossing(times, states, lambda a: l1(a - A_inf) < level * size)


def centre_event(times, lines, centre, level=CENTRE_LEVEL) -> float | None:
    """First T with A(centre) < level max A on the line (lines: A at the line's nodes;
    ``centre``: the index of the centre node)."""
    return first_crossing(times, lines, lambda a: a[centre] < level * np.max(a))


def ridges(line, prominence=RIDGE_PROMINENCE) -> int:
    """Number of interior maxima of the sampled line with a prominence above
    ``prominence`` times its range."""
    span = np.max(line) - np.min(line)
    return 0 if not span > 0 else len(find_peaks(line, prominence=prominence * span)[0])


def ridge_merge_time(times, lines) -> float | None:
    """First T at which at most two ridges remain (after more than two at the start)."""
    if not lines or ridges(lines[0]) <= 2:
        return None
    return first_crossing(times, lines, lambda a: ridges(a) <= 2)
