"""The nodes of the radial meshes on [0, 1] (dolfinx_halo.geometry.radial scales them
to a droplet's radius): geometric grading from the centre, uniform cells, grading
toward the boundary."""

import numpy as np


def graded_nodes(r_min, q, h_far, h_edge, q_edge) -> np.ndarray:
    """[r_min, 1]: nodes r_min q^k while a cell (q - 1) r is below h_far, then uniform cells of
    at most h_far; with ``h_edge`` (not None) < h_far, the cells shrink toward R = 1 to h_edge there (see
    :func:`marched_nodes`)."""
    x = [r_min]
    while (q - 1.0) * x[-1] < h_far and x[-1] * q < 1.0:
        x.append(x[-1] * q)
    if h_edge is None:
        tail = np.linspace(x[-1], 1.0, max(1, int(np.ceil((1.0 - x[-1]) / h_far - 1e-9))) + 1)
        return np.concatenate([x[:-1], tail])
    return marched_nodes([r_min], lambda r: min(h_far, (q - 1.0) * r, h_edge + (q_edge - 1.0) * (1.0 - r)))


def focused_nodes(h0, q, h_far, h_edge, q_edge) -> np.ndarray:
    """[0, 1]: cells h0 from R = 0 until a cell (q - 1) r is larger, then growing by q until
    h_far, then uniform; with ``h_edge``, shrinking toward R = 1 as in :func:`graded_nodes`."""
    edge = (lambda r: h_edge + (q_edge - 1.0) * (1.0 - r)) if h_edge is not None else (lambda r: np.inf)
    return marched_nodes([0.0], lambda r: min(h_far, max(h0, (q - 1.0) * r), edge(r)))


def marched_nodes(start, size) -> np.ndarray:
    """``start`` (sorted nodes), then nodes x + size(x) until R = 1 (the last cell between
    half and one and a half of its size)."""
    x = list(start)
    while x[-1] + 1.5 * size(x[-1]) < 1.0:
        x.append(x[-1] + size(x[-1]))
    x.append(1.0)
    return np.array(x)
