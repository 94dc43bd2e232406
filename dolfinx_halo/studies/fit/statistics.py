"""What a least-squares fit's Jacobian says about its parameters.

At the minimum theta* (logarithms of the parameters and scales) with
residuals r (n of them) and Jacobian J (n x m), the Gauss-Newton Hessian
gives the covariance

    C = s^2 (J^T J)^-1,      s^2 = |r|^2 / (n - m),

so sqrt(C_jj) is parameter j's relative standard error (theta_j = ln p_j).
The singular value decomposition J / s = U S V^T (of the model parameters'
columns, the scales projected out) names the combinations the data determine: the combination prod_j p_j^(V_jk) has the
standard error 1 / S_k in its logarithm. Verdicts: a relative standard error
below DETERMINED is determined, above UNDETERMINED not determined (a one-sigma
range wider than a factor e^0.5 = 1.65), poorly determined between.
"""

from typing import Any

import numpy as np

DETERMINED, UNDETERMINED = 0.1, 0.5
#: singular values below this fraction of the largest are treated as zero (the combination: not determined)
RANK_TOL = 1e-10


def gauss_newton(J, r, labels, parameters=None) -> dict[str, Any]:
    """{'covariance', 'correlation', 'labels', 'relative_standard_errors',
    'singular_values', 'combinations', 'sigma', 'dof'} of the fit (see the module
    docstring); ``labels`` names J's columns, the first ``parameters`` of which
    are the model's (the rest: scales). The combinations are those of the model's
    parameters with the scales refitted (the SVD of J's parameter columns with
    the scale columns' span projected out: their marginal information), smallest
    singular value first, each {'exponents': {label: power}, 'standard_error'}
    (of its logarithm)."""
    n, m = J.shape
    parameters = m if parameters is None else parameters
    dof = n - m
    s2 = float(r @ r) / dof if dof > 0 else np.nan
    C = _pseudo_inverse_normal(J / np.sqrt(s2))
    se = np.sqrt(np.diag(C))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = C / np.outer(se, se)
    Jp = J[:, :parameters] / np.sqrt(s2)
    if parameters < m:
        Q, _ = np.linalg.qr(J[:, parameters:])
        Jp = Jp - Q @ (Q.T @ Jp)
    _, S, Vt = np.linalg.svd(Jp, full_matrices=False)
    combos = []
    for k in np.argsort(S):
        v = Vt[k] / np.max(np.abs(Vt[k]))
        combos.append({"exponents": {lab: float(round(x, 3)) for lab, x in zip(labels, v) if abs(x) >= 0.01},
                       "standard_error": float(1.0 / S[k]) if S[k] > RANK_TOL * S.max() else np.inf})
    return {"covariance": C.tolist(), "correlation": corr.tolist(), "labels": list(labels),
            "relative_standard_errors": dict(zip(labels, se.tolist())), "singular_values": S.tolist(),
            "combinations": combos, "sigma": float(np.sqrt(s2)), "dof": dof}


def _pseudo_inverse_normal(scaled):
    """(scaled^T scaled)^-1 by the SVD; inf in the rows and columns of parameters
    that the singular values below RANK_TOL touch (no error exists there)."""
    _, S, Vt = np.linalg.svd(scaled, full_matrices=False)
    keep = S > RANK_TOL * S[0]
    inv = np.zeros_like(S)
    inv[keep] = 1.0 / S[keep] ** 2
    C = (Vt.T * inv) @ Vt
    C[:, ~_full(keep, Vt)] = np.inf
    C[~_full(keep, Vt), :] = np.inf
    return C


def _full(keep, Vt):
    """Columns (parameters) untouched by the singular values dropped."""
    if keep.all():
        return np.ones(Vt.shape[1], bool)
    return np.all(np.abs(Vt[~keep]) < 1e-8, axis=0)


def verdict(spread) -> str:
    """'determined', 'poorly determined' or 'not determined' of a parameter whose
    logarithm's spread (its relative standard error, or the half-width of its
    profile interval in ln units) is ``spread``."""
    if not np.isfinite(spread) or spread > UNDETERMINED:
        return "not determined"
    return "determined" if spread <= DETERMINED else "poorly determined"


def combination_words(combination) -> str:
    """e.g. 'alpha^1 Gamma^-0.32'."""
    return " ".join(f"{lab}^{x:g}" for lab, x in combination["exponents"].items())


def in_words(estimates, stats, names, intervals=None, widths=None) -> str:
    """The fit's verdict on each fitted parameter (from its profile interval where
    ``intervals`` has one, its relative standard error otherwise) and on the
    combinations the data determine poorly or not at all, in plain words."""
    parts = []
    for n in names:
        rse = stats["relative_standard_errors"][n]
        err = "" if not np.isfinite(rse) else f" +- {rse * estimates[n]:.3g} ({100 * rse:.3g} %)"
        if intervals and n in intervals:
            low, high = intervals[n]["low"], intervals[n]["high"]
            span = (f"{low:.3g} to {high:.3g}" if low is not None and high is not None else
                    f"above {low:.3g}, no upper bound" if low is not None else
                    f"below {high:.3g}, no lower bound" if high is not None else "unbounded")
            err += f", profile interval {span}"
        parts.append(f"{n} = {estimates[n]:.4g}{err}: {verdict(widths[n] if widths else rse)}")
    words = "; ".join(parts) + "."
    loose = [c for c in stats["combinations"] if not c["standard_error"] <= DETERMINED
             and any(lab in names for lab in c["exponents"])]
    if loose:
        words += " " + " ".join(
            f"The combination {combination_words(c)} is {verdict(c['standard_error'])} (standard error "
            f"of its logarithm {c['standard_error']:.3g})." for c in loose)
    tight = [c for c in stats["combinations"] if c["standard_error"] <= DETERMINED
             and any(lab in names for lab in c["exponents"])]
    if tight:
        words += " Determined: " + "; ".join(f"{combination_words(c)} (standard error of its logarithm "
                                             f"{c['standard_error']:.2g})" for c in tight) + "."
    return words
