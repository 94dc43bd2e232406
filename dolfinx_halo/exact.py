"""Closed forms the model is checked against.

Inelastic network (alpha = 0, M = 0), unit ball of dimension d: the steady
velocity is V = -V0 R and

    A(R) = c + (1 - c) R^(Gamma/V0 - d),   c = B / (Gamma - d V0),
    e(R) = c' + (e_b - c') R^(1/V0 - d),   c' = 1 / (1 - d V0),

so with B = 0 the density rises toward the centre iff V0 > Gamma / d (the
paper writes 'V0 > 3 Gamma' for d = 3). For any alpha and M with the linear
relaxation law the steady volume means are exact: mean A = (d V0 + B) / Gamma,
mean e = 1 + d V0 e_b.
"""

def density_alpha0(R, Gamma, V0, B=0.0, d=3):
    """Steady A(R) of the inelastic network (R: numbers, an array or a UFL
    expression)."""
    c = B / (Gamma - d * V0)
    return c + (1.0 - c) * R ** (Gamma / V0 - d)


def strain_alpha0(R, V0, e_b=1.0, d=3):
    """Steady e(R) of the inelastic network, linear relaxation law:
    e = c + (e_b - c) R^(1/V0 - d), c = 1 / (1 - d V0)."""
    c = 1.0 / (1.0 - d * V0)
    return c + (e_b - c) * R ** (1.0 / V0 - d)


def location_alpha0(Gamma, V0, d=3):
    """Where the steady A of the inelastic network (B = 0) is largest:
    'centre' if V0 > Gamma / d, 'edge' if V0 < Gamma / d (flat if equal)."""
    ratio = Gamma / V0 - d
    return "centre" if ratio < 0 else ("edge" if ratio > 0 else "flat")


def mean_density(Gamma, V0, B=0.0, d=3):
    """Steady volume mean of A (any alpha, M; unit ball)."""
    return (d * V0 + B) / Gamma


def mean_strain(V0, e_b=1.0, d=3):
    """Steady volume mean of e (linear relaxation law; unit ball)."""
    return 1.0 + d * V0 * e_b
