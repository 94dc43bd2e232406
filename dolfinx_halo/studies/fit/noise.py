"""The noise models of a fit: how a point's variance depends on the model's mean there.

A point's variance is sigma^2 V(mu) / w: w the data's own weight (1, or a ring's pixel count),
mu = s A the fitted mean, sigma^2 estimated from the residuals, and

* additive: V = 1 (noise of one size everywhere);
* proportional: V = (mu + offset)^2 (multiplicative noise, a fixed relative error of the
  signal as recorded: the offset is the background subtracted from the intensity);
* poisson: V = mu + offset (photon counts with a gain folded into sigma^2; the background's
  photons count too).

V is floored at FLOOR of its largest value (a point where the model is 0 would otherwise weigh
without bound). The weights come from the model, never from the noisy data: the fit is
iteratively reweighted (w / V(mu) at the current estimate, refitted from it) until the
parameters move by less than TOL in ln units (quasi-likelihood; at most ITERATIONS refits).
"""

import numpy as np

NOISE_MODELS = ("additive", "proportional", "poisson")
FLOOR = 0.01
TOL, ITERATIONS = 1e-6, 8


def variance(noise, mu, offset=0.0) -> np.ndarray:
    """V(mu) of the noise model ``noise`` (see the module docstring), floored."""
    mu = np.asarray(mu, float)
    if noise == "additive":
        return np.ones_like(mu)
    if noise == "proportional":
        v = (mu + offset) ** 2
    elif noise == "poisson":
        v = np.abs(mu + offset)
    else:
        raise ValueError(f"the noise model is one of {', '.join(NOISE_MODELS)}, not {noise!r}")
    return np.maximum(v, FLOOR * max(float(np.max(v)), 1e-300))


def model_weights(noise, base, mu, offset=0.0) -> np.ndarray:
    """The weights base / V(mu), scaled to the mean of ``base`` over the weighted points."""
    w = np.asarray(base, float) / variance(noise, mu, offset)
    used = np.asarray(base) > 0
    return w * (np.mean(np.asarray(base)[used]) / np.mean(w[used]))
