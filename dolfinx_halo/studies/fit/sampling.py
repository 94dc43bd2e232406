"""How the model's nodes are sampled at the data's radii: the P1 interpolant, or, for an image,
its blur by the optics. What an image records of a radial density is its Gaussian blur
in the image plane (a confocal section; its axial extent is not modelled),

    (G * A)(r) = int_0^1 A(r') (r' / s^2) exp(-(r - r')^2 / (2 s^2)) I0e(r r' / s^2) dr',

s the point spread's standard deviation in droplet radii, I0e(x) = exp(-x) I0(x) the scaled
modified Bessel function (the azimuthal integral of the 2D Gaussian), A = 0 outside the droplet
(the background is subtracted). Linear in A: a matrix from the mesh's nodes to the data's radii
(the trapezoidal rule on QUADRATURE points of [0, 1]), the sensitivities mapped alike. A step
blurred so has its 25-75 % width 1.349 s: an image's measured edge width gives s."""

import numpy as np
from scipy.special import i0e


QUADRATURE = 4001
#: the 25-75 % width of a Gaussian-blurred step, in standard deviations (2 x 0.6745)
STEP_WIDTH = 1.3489795003921634


def blur_matrix(nodes, points, sigma, height=0.0) -> np.ndarray:
    """(len(points), len(nodes)): the blurred P1 interpolant at ``points`` (droplet radii) of the
    values at ``nodes``; ``sigma`` 0 is the interpolant itself. On a section at ``height`` from
    the centre the points and the quadrature are in its plane (out to sqrt(1 - height^2)) and the
    density is taken at sqrt(r^2 + height^2)."""
    def radial(r) -> np.ndarray:
        return np.sqrt(np.asarray(r, float) ** 2 + height ** 2)
    if sigma <= 0:
        return interpolation_matrix(nodes, radial(points))
    rq = np.linspace(0.0, np.sqrt(1.0 - height ** 2), QUADRATURE)
    w = np.full(QUADRATURE, rq[1] - rq[0])
    w[[0, -1]] *= 0.5
    r = np.asarray(points, float)[:, None]
    kernel = (rq / sigma ** 2) * np.exp(-(r - rq) ** 2 / (2 * sigma ** 2)) * i0e(r * rq / sigma ** 2)
    return (kernel * w) @ interpolation_matrix(nodes, radial(rq))


def interpolation_matrix(nodes, points) -> np.ndarray:
    """The (len(points), len(nodes)) matrix of the P1 interpolant at ``points`` of the
    values at ``nodes`` (1D, in any order); points beyond the nodes take the nearest end."""
    order = np.argsort(nodes)
    x = nodes[order]
    P = np.zeros((len(points), len(nodes)))
    j = np.clip(np.searchsorted(x, points) - 1, 0, len(x) - 2)
    t = np.clip((points - x[j]) / (x[j + 1] - x[j]), 0.0, 1.0)
    rows = np.arange(len(points))
    P[rows, order[j]] = 1.0 - t
    P[rows, order[j + 1]] += t
    return P
