"""What happens at the centre of a steady state: the local power laws of A and e.

Near a stagnation point the flow is V ~ -kappa r, and the steady transport
V A' + A div V + Gamma A = B gives A ~ c + C r^pA with pA = Gamma / kappa - d
(e ~ c' + C' r^pe, pe = 1 / kappa - d, for the linear relaxation law). pA < 0:
the density is singular at the centre (alpha = 0: kappa = V0, singular when
d V0 > Gamma); no value at r = 0 exists. kappa comes from the computed flow,
-V / r at the radius the profile is resolved to; with alpha > 0 the elastic
stress sets it (docs/numerics.md, "Singular centres").

The exponents are fitted from the profile over its innermost resolved window:
the innermost [r, WINDOW r], r <= REACH, with at least MIN_NODES nodes over which
the local slope d ln u / d ln r is constant to SLOPE_TOL (1 + |slope|); its lower
end is the radius the profile is resolved down to.
"""

import numpy as np

WINDOW, MIN_NODES, SLOPE_TOL = 4.0, 5, 0.02
#: a window is the centre's only if it starts within this radius (further out, a constant
#: slope is the flank of a shell, not a power law at the centre)
REACH = 0.1
#: an exponent below this is a singular centre (A unbounded)
SINGULAR = -0.01


def fit_window(r, u):
    """(resolved radius, exponent) of u ~ C r^p over the innermost window where the
    local slope is constant; (nan, nan) when there is none."""
    keep = r > 0
    r, u = r[keep], u[keep]
    with np.errstate(all="ignore"):
        s = np.diff(np.log(np.abs(u))) / np.diff(np.log(r))
    s[(u[:-1] <= 0) | (u[1:] <= 0)] = np.nan
    rs = r[:-1]
    for k in range(len(s)):
        if rs[k] > REACH:
            break
        j = np.searchsorted(rs, WINDOW * rs[k], side="right")
        if j - k < MIN_NODES:
            if j >= len(s):
                break
            continue
        w = s[k:j]
        if np.all(np.isfinite(w)) and w.max() - w.min() <= SLOPE_TOL * (1.0 + abs(np.mean(w))):
            return float(rs[k]), float(np.mean(w))
    return float("nan"), float("nan")


def centre_report(profile, params, d):
    """summary.json's 'centre': the fitted and predicted exponents of A and e,
    kappa, the radius the profile is resolved down to, and whether A is singular."""
    r, A, e, V = profile["r"], profile["A"], profile["e"], profile["V"]
    r_A, p_A = fit_window(r, A)
    r_e, p_e = fit_window(r, e)
    resolved = r_A if np.isfinite(r_A) else (r_e if np.isfinite(r_e) else float(r[r > 0][0]))
    inside = r > 0
    kappa = float(np.interp(resolved, r[inside], -V[inside] / r[inside]))
    linear = params.relaxation == "linear"
    out = {"kappa": kappa, "resolved_to": resolved,
           "A_exponent": p_A, "A_exponent_predicted": params.Gamma / kappa - d if kappa > 0 else None,
           "e_exponent": p_e, "e_exponent_predicted": 1.0 / kappa - d if kappa > 0 and linear else None}
    # fitted where the profile resolves a power law, else predicted from the flow (a uniform mesh)
    predicted = out["A_exponent_predicted"]
    out["singular"] = bool(p_A < SINGULAR) if np.isfinite(p_A) else bool(predicted is not None and
                                                                        predicted < SINGULAR)
    return out


def resolved_peak(profile, centre):
    """(peak A, its r) over the resolved part of the profile: r >= resolved_to where
    A is singular (no node value at a singular point is a peak), else everywhere."""
    r, A = profile["r"], profile["A"]
    keep = r >= centre["resolved_to"] if centre["singular"] else np.ones(len(r), dtype=bool)
    i = int(np.argmax(np.where(keep, A, -np.inf)))
    return float(A[i]), float(r[i])
