"""What happens at the centre of a steady state: the local power laws of A and e.

The force balance integrates to div V = c - S (S = alpha A^nu (1 - e) + M A);
the steady transport is V A' + A div V = B - Gamma A (and V e' + e div V = 1 - e
for the linear law). Two regimes (docs/numerics.md, "What the centre holds"):

stagnation  S bounded at the centre: V ~ -kappa r, A ~ c + C r^pA with
            pA = Gamma / kappa - d, e ~ r^pe with pe = 1 / kappa - d. pA < 0:
            singular (alpha = 0: kappa = V0, singular when d V0 > Gamma); the
            flux into the centre, ~ r^(pA + d), vanishes (pA > -d for Gamma > 0).
myosin      M A singular and dominant: div V ~ -M A, V ~ -k r^(1 - d/2),
            A ~ r^(-d/2), e ~ r^(-d/2): a finite flux of A and of e enters the
            centre, which holds point masses F_A / Gamma and F_e (steady).

The regime is read from the computed flow (the fitted exponent of -V: 1 or
1 - d/2); kappa is -V / r at the radius the profile is resolved to (where no power law is
resolved, the least-squares slope of -V against r over r <= REACH).

The exponents are fitted from the profile over its innermost resolved window:
the innermost [r, WINDOW r], r <= REACH, with at least MIN_NODES nodes over which
the local slope d ln u / d ln r is constant to SLOPE_TOL (1 + |slope|); its lower
end is the radius the profile is resolved down to.
"""

from typing import Any

import numpy as np

WINDOW, MIN_NODES, SLOPE_TOL = 4.0, 5, 0.02
#: a window is the centre's only if it starts within this radius (further out, a constant
#: slope is the flank of a shell, not a power law at the centre)
REACH = 0.1
#: an exponent below this is a singular centre (A unbounded)
SINGULAR = -0.01


def fit_window(r, u) -> tuple[float, float]:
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


#: fitted and predicted exponents agree to this (relative to max(1, |predicted|))
AGREE = 0.02
#: the flow's exponent names the regime within this
REGIME_TOL = 0.1


def fit_power(r, u) -> tuple[float, float]:
    """(resolved radius, p) of u ~ c + C r^p near the centre, from the slope of
    |du/dr| ~ r^(p - 1) (the constant c, B / (Gamma - d kappa) for A and
    1 / (1 - d kappa) for e at a stagnation point, hides p in ln u's slope)."""
    keep = r > 0
    r, u = r[keep], u[keep]
    if len(r) < 3:
        return float("nan"), float("nan")
    mid = np.sqrt(r[1:] * r[:-1])
    r0, slope = fit_window(mid, np.abs(np.diff(u) / np.diff(r)))
    return r0, slope + 1.0


def centre_report(profile, params, d) -> dict[str, Any]:
    """summary.json's 'centre': the regime, the fitted and predicted exponents of
    A, e and the flow, kappa, the radius the profile is resolved down to, whether
    A is singular, and 'law_agrees' (fitted and predicted exponents of a singular
    centre within AGREE; None for a regular one)."""
    r, A, e, V = profile["r"], profile["A"], profile["e"], profile["V"]
    r_A, p_A = fit_power(r, A)
    r_e, p_e = fit_power(r, e)
    r_V, p_V = fit_window(r, -V)
    resolved = r_A if np.isfinite(r_A) else (r_e if np.isfinite(r_e) else float(r[r > 0][0]))
    inside = r > 0
    if np.isfinite(r_A) or np.isfinite(r_e):
        kappa = float(np.interp(resolved, r[inside], -V[inside] / r[inside]))
    else:  # no power law resolved (a uniform or 2D/3D mesh): V ~ -kappa r fitted over r <= REACH, where
        # -V / r at the first sample is the innermost cell's error (ball, h = 1/32 there: 0.84 against 0.59)
        near = inside & (r <= REACH)
        kappa = float(np.sum(-V[near] * r[near]) / np.sum(r[near] ** 2)) if near.sum() >= 2 else \
            float(np.interp(resolved, r[inside], -V[inside] / r[inside]))
    linear = params.relaxation == "linear"
    myosin = params.M > 0 and np.isfinite(p_V) and abs(p_V - (1.0 - d / 2.0)) <= REGIME_TOL
    if myosin:
        regime, pred_A, pred_e, pred_V = "myosin", -d / 2.0, (-d / 2.0 if linear else None), 1.0 - d / 2.0
    else:
        regime, pred_V = "stagnation", 1.0
        pred_A = params.Gamma / kappa - d if kappa > 0 else None
        pred_e = 1.0 / kappa - d if kappa > 0 and linear else None
    out = {"regime": regime, "kappa": kappa, "resolved_to": resolved,
           "A_exponent": p_A, "A_exponent_predicted": pred_A,
           "e_exponent": p_e, "e_exponent_predicted": pred_e,
           "V_exponent": p_V, "V_exponent_predicted": pred_V}
    # fitted where the profile resolves a power law, else predicted from the flow (a uniform mesh)
    out["singular"] = bool(p_A < SINGULAR) if np.isfinite(p_A) else bool(pred_A is not None and pred_A < SINGULAR)
    out["law_disagreement"] = law_disagreement(out) if out["singular"] else None
    out["law_agrees"] = None if not out["singular"] else bool(out["law_disagreement"] <= AGREE)
    return out


def law_disagreement(centre) -> float:
    """The largest relative gap between a fitted exponent and the regime's
    prediction, over the flow and the fields the law makes singular (predicted
    exponent < 0: a regular field's slope is set by lower-order couplings, not by
    the law); 0.0 where nothing of that was fitted (no evidence against the law)."""
    gaps = []
    for name in ("A", "e", "V"):
        fitted, predicted = centre[f"{name}_exponent"], centre[f"{name}_exponent_predicted"]
        if predicted is None or not np.isfinite(fitted) or (name != "V" and predicted >= 0):
            continue
        gaps.append(abs(fitted - predicted) / max(1.0, abs(predicted)))
    return float(max(gaps)) if gaps else 0.0


def resolved_peak(profile, centre) -> tuple[float, float]:
    """(peak A, its r) over the resolved part of the profile: r >= resolved_to where
    A is singular (no node value at a singular point is a peak), else everywhere."""
    r, A = profile["r"], profile["A"]
    keep = r >= centre["resolved_to"] if centre["singular"] else np.ones(len(r), dtype=bool)
    i = int(np.argmax(np.where(keep, A, -np.inf)))
    return float(A[i]), float(r[i])
