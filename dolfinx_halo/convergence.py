"""Evidence of convergence: Richardson extrapolation of a sequence of answers
at refined resolutions (cells, time steps, tolerances), with its observed order."""

import numpy as np

#: an observed order below this is no convergence: no limit is extrapolated
MIN_ORDER = 0.5


def richardson(values, ratio) -> tuple[float | None, float | None]:
    """(limit, observed order) of a sequence refined by ``ratio`` each time
    (the three last values: order p = log(d1 / d2) / log(ratio)); the limit is
    None when one of them is None (not backed by its checks) or the
    differences do not shrink at order MIN_ORDER or more."""
    v = list(values[-3:])
    if len(v) < 3 or any(x is None for x in v):
        return None, None
    d1, d2 = v[-2] - v[-3], v[-1] - v[-2]
    if d2 == 0:
        return float(v[-1]), None
    if d1 / d2 <= 1:
        return None, None
    p = np.log(d1 / d2) / np.log(ratio)
    if p < MIN_ORDER:
        return None, float(p)
    return float(v[-1] + d2 / (ratio ** p - 1.0)), float(p)


def backed(runs) -> list:
    """The runs' values (dicts with 'value' and 'status') where every check passed ('completed'),
    None where not: a sequence :func:`richardson` extrapolates only where each is backed."""
    return [r["value"] if r["status"] == "completed" else None for r in runs]
