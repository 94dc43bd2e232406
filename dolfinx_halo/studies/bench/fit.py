"""The fit's run time against error, and its targets on synthetic data.

Rows 'fit sphere': a noise-free synthetic profile of FIT_TRUTH (60 points, made
on SYNTHETIC_CELLS cells) fitted on coarser graded meshes: the error is the
largest relative error of the three estimates (the mesh's), the time the whole
fit (coarse grid, three local searches, profile intervals). The targets (not
--quick): 3 % noise, one droplet and three (10, 15, 20 um sharing v0 / lambda),
noise of a fixed size (3 % of the maximum) and relative noise (3 % of each
value, weights 1 / max(I, 2 % of max)^2), over SEEDS; one droplet at the paper's
halo (alpha 0.1, Gamma 2.5, V0 1); the bootstrap of one; alpha = 0.001's verdict.
"""

import time
from dataclasses import replace
from typing import Any

import numpy as np

from ...parameters import Parameters
from ..fit import Profile, bootstrap, droplets, fit, synthetic_profile

FIT_TRUTH = Parameters(alpha=0.15, Gamma=3.1, V0=0.8)
NAMES = ("Gamma", "V0", "alpha")
SYNTHETIC_CELLS = 800
SEEDS = 10


def fit_rows(quick, log) -> tuple[list[dict[str, Any]], dict[str, Any] | None]:
    """The rows of the fit's work-precision (and, unless ``quick``, the targets' summary)."""
    clean = synthetic_profile(FIT_TRUTH, points=60, noise=0.0, scale=250.0, cells=SYNTHETIC_CELLS)
    rows: list[dict] = []
    previous: float | None = None
    for cells in (50, 100) if quick else (50, 100, 200, 400):
        t = time.perf_counter()
        result = fit([clean], "sphere", NAMES, cells=cells)
        wall = time.perf_counter() - t
        error = max(abs(result.estimates[n] / getattr(FIT_TRUTH, n) - 1) for n in NAMES)
        order: float | None = None if previous is None else float(np.log(previous / error) / np.log(2.0))
        rows.append({"case": "fit sphere", "method": "trust region, 3 starts", "cells": cells, "wall_s": wall,
                     "solve_s": wall, "error": error, "order": order, "status": "fitted"})
        log(f"bench: fit sphere, {cells} cells: largest relative error {error:.2e} in {wall:.2f} s")
        previous = error
    return rows, None if quick else targets(log)


def _noisy(profile, seed, relative):
    """``profile`` (noise-free) with 3 % noise: of each value (relative) or of the maximum."""
    rng = np.random.default_rng(seed)
    I = profile.intensity
    if relative:
        noisy = I * (1 + 0.03 * rng.standard_normal(len(I)))
        return replace(profile, intensity=noisy, weight=1.0 / np.maximum(np.abs(noisy), 0.02 * np.max(I)) ** 2)
    return replace(profile, intensity=I + 0.03 * np.max(I) * rng.standard_normal(len(I)))


def _facts(result, truth):
    return {"wall_s": result.wall_s, **{n: {"estimate": result.estimates[n],
                                            "relative_error": result.estimates[n] / getattr(truth, n) - 1,
                                            "relative_se": result.standard_errors[n] / result.estimates[n],
                                            "z": (result.estimates[n] - getattr(truth, n)) / result.standard_errors[n],
                                            "verdict_spread": result.spreads[n]} for n in NAMES}}


def targets(log) -> dict[str, Any]:
    """{'one', 'three' per noise model: per-seed facts and their summary, 'bootstrap', 'alpha_0.001'}."""
    out: dict[str, Any] = {}
    clean: list[Profile] | Profile
    result: Any  # a FitResult (its intervals: a dict here)
    clean_one = synthetic_profile(FIT_TRUTH, points=60, noise=0.0, scale=250.0, cells=SYNTHETIC_CELLS,
                                  radius_um=10.0, name="droplet_10um")
    clean_three = droplets(FIT_TRUTH, [10.0, 15.0, 20.0], points=60, noise=0.0, scale=250.0, cells=SYNTHETIC_CELLS)
    for relative in (False, True):
        noise = "relative" if relative else "fixed"
        for label, clean in (("one", [clean_one]), ("three", clean_three)):
            facts = []
            for seed in range(SEEDS):
                data = [_noisy(p, 100 * seed + k, relative) for k, p in enumerate(clean)]
                facts.append(_facts(fit(data, "sphere", NAMES), FIT_TRUTH))
            out[f"{label}_{noise}"] = {"seeds": facts, "summary": _summary(facts)}
            log(f"bench: fit targets, {label} droplet(s), {noise} noise: {_summary(facts)}")
    halo = Parameters(alpha=0.1, Gamma=2.5, V0=1.0)  # the paper's halo: the point has none
    clean = synthetic_profile(halo, points=60, noise=0.0, scale=250.0, cells=SYNTHETIC_CELLS)
    facts = [_facts(fit([_noisy(clean, seed, False)], "sphere", NAMES), halo) for seed in range(SEEDS)]
    out["one_fixed_at_the_halo"] = {"seeds": facts, "summary": _summary(facts)}
    log(f"bench: fit targets at the halo (0.1, 2.5, 1), one droplet, fixed noise: {_summary(facts)}")
    data = [_noisy(clean_one, 1, False)]
    result = fit(data, "sphere", NAMES)
    t = time.perf_counter()
    out["bootstrap"] = {**bootstrap(result, 100), "wall_s": time.perf_counter() - t,
                        "standard_errors": {n: result.standard_errors[n] / result.estimates[n] for n in NAMES}}
    log(f"bench: fit bootstrap (100 refits): Gauss-Newton / bootstrap standard error {out['bootstrap']['ratio']}")
    weak = replace(FIT_TRUTH, alpha=0.001)
    clean = synthetic_profile(weak, points=60, noise=0.0, scale=250.0, cells=SYNTHETIC_CELLS)
    verdicts = []
    for seed in range(5):
        result = fit([_noisy(clean, seed, False)], "sphere", NAMES)
        verdicts.append({"alpha": result.estimates["alpha"], "interval": result.intervals["alpha"],
                         "verdict": "not determined" if result.spreads["alpha"] > 0.5 else "determined or poorly",
                         "words": result.words, "wall_s": result.wall_s})
    out["alpha_0.001"] = verdicts
    log("bench: fit alpha = 0.001: " + ", ".join(v["verdict"] for v in verdicts))
    return out


def _summary(facts):
    """Per parameter: the median relative standard error, how many seeds are within 5 % and within 2
    standard errors of the truth; the largest wall time."""
    out = {"seeds": len(facts), "max_wall_s": max(f["wall_s"] for f in facts)}
    for n in NAMES:
        out[n] = {"median_relative_se": float(np.median([f[n]["relative_se"] for f in facts])),
                  "within_5_percent": sum(abs(f[n]["relative_error"]) <= 0.05 for f in facts),
                  "within_2_se": sum(abs(f[n]["z"]) <= 2 for f in facts)}
    return out
