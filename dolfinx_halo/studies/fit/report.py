"""The files of a fit: fit.json (estimates, errors, covariance, verdicts, the
starts), fitted.csv (data, model and residual at every point), fit.png (the
data and the fitted profiles, the residuals below), velocity.png (with a
velocity profile), recovery.png (with a FRAP recovery) and case.json (the first
droplet's fitted case, re-runnable with ``solve --config``)."""

import math
import os
from dataclasses import replace
from typing import Any

import numpy as np

from ...compat import DOLFINX_VERSION
from ...io.files import write_csv, write_json
from .statistics import verdict


def summary(result, bootstrap=None) -> dict[str, Any]:
    """fit.json's dict of a FitResult."""
    problem, stats = result.problem, result.stats
    names = problem.names
    rse = stats["relative_standard_errors"]
    states = problem.state(result.theta)
    residuals = problem.residuals(result.theta)
    drops, start = [], 0
    for k, (p, params, s) in enumerate(zip(problem.profiles, result.params, result.scales)):
        n = len(p.R)
        r = residuals[start:start + n]
        start += n
        drops.append({"name": p.name, "radius_um": p.radius_um, "points": n, "V0": params.V0, "scale": s,
                      "scale_relative_standard_error": rse[f"scale_{k}"],
                      "residual_rms": float(np.sqrt(np.mean(r ** 2))),
                      "peak_A": states[k][2].get("peak_A"), "peak_r": states[k][2].get("peak_r")})
    radius = problem.profiles[0].radius_um
    out = {"geometry": problem.case.geometry, "cells": problem.cells, "fitted": names,
           "fixed": {n: v for n, v in problem.base.as_dict().items() if n not in names},
           "estimates": result.estimates, "standard_errors": result.standard_errors,
           "relative_standard_errors": {n: rse[n] for n in names},
           "verdicts": {n: verdict(result.spreads[n]) for n in names},
           "profile_intervals": result.intervals, "spreads": result.spreads,
           "noise": result.noise, "reweightings": result.reweightings,
           "interval_95": None if result.intervals_95 is None else
           {n: [v["low"], v["high"]] for n, v in result.intervals_95.items()},
           "words": result.words, "labels": stats["labels"], "covariance": stats["covariance"],
           "correlation": stats["correlation"], "singular_values": stats["singular_values"],
           "combinations": stats["combinations"], "sigma": stats["sigma"], "dof": stats["dof"],
           "residual_norm": float(np.linalg.norm(residuals)), "droplets": drops,
           "starts": [{"start": _values(problem, r["start"]), "end": _values(problem, r["theta"]),
                       "cost": r["cost"], "evaluations": r["nfev"], "same_minimum": r["same_minimum"],
                       "message": r["message"]} for r in result.runs],
           "grid": {"points": len(result.grid), "without_steady_state": sum(c is None for _, c in result.grid)},
           "steady_solves": problem.solves, "wall_s": result.wall_s, "dolfinx_version": DOLFINX_VERSION}
    if radius is not None and "V0" in names:  # V0 = v0 / (lambda r0): the droplets share v0 / lambda
        out["v0_over_lambda_um"] = result.estimates["V0"] * radius
        out["v0_over_lambda_um_standard_error"] = result.standard_errors["V0"] * radius
    flows = problem.flow(result.theta)
    out["velocity"] = [{"droplet": k, "points": len(v.R), "V_at_outermost": float(f[0][np.argmax(v.R)]),
                        "residual_rms": float(np.sqrt(np.mean((v.intensity - f[0]) ** 2)))}
                       for k, (v, f) in enumerate(zip(problem.velocities, flows)) if v is not None and f is not None]
    out["recovery"] = [{"droplet": k, "points": len(c.t), "region": list(c.region),
                        "residual_rms": float(np.sqrt(np.mean((c.F - f[0]) ** 2)))}
                       for k, (c, f) in enumerate(zip(problem.recoveries, problem.recovered(result.theta)))
                       if c is not None and f is not None]
    if bootstrap is not None:
        out["bootstrap"] = bootstrap
    return out


def _values(problem, theta):
    values = {n: float(math.exp(t)) for n, t in zip(problem.names, theta)}
    values.update({f"scale_{k}": float(s) for k, s in enumerate(problem.scales(theta))})
    return values


def write(result, out, comm, bootstrap=None, images=()) -> dict[str, Any]:
    """Write fit.json, fitted.csv, fit.png and case.json into ``out`` (and, for ``images``,
    ImageProfiles, the profiles they gave: profile.csv, or profile_K.csv each); returns fit.json's dict."""
    data = summary(result, bootstrap)
    problem = result.problem
    if comm.rank == 0:
        os.makedirs(out, exist_ok=True)
    if images:
        names = profile_names(len(images))
        data["images"] = [{**made.facts(), "profile": name} for made, name in zip(images, names)]
        for made, name in zip(images, names):
            write_csv(os.path.join(out, name), made.columns, comm)
    write_json(os.path.join(out, "fit.json"), data, comm)
    states = problem.state(result.theta)
    columns: dict[str, list] = {"droplet": [], "R": [], "intensity": [], "weight": [], "model": [], "residual": []}
    for k, (p, (A, _, _), s) in enumerate(zip(problem.profiles, states, result.scales)):
        columns["droplet"] += [k] * len(p.R)
        columns["R"] += list(p.R)
        columns["intensity"] += list(p.intensity)
        columns["weight"] += list(p.weight)
        columns["model"] += list(s * A)
        columns["residual"] += list(p.intensity - s * A)
    write_csv(os.path.join(out, "fitted.csv"), columns, comm)
    case = replace(problem.case, params=result.params[0], stability=True, refine=None, diagnose=True)
    write_json(os.path.join(out, "case.json"), case.to_dict(), comm)
    if comm.rank == 0:
        plot(result, os.path.join(out, "fit.png"), images)
        if data["velocity"]:
            plot_velocity(result, os.path.join(out, "velocity.png"))
        if data["recovery"]:
            plot_recovery(result, os.path.join(out, "recovery.png"))
    comm.barrier()
    return data


def profile_names(n) -> list[str]:
    """The files an image fit writes its profiles to: profile.csv, or profile_K.csv for several."""
    return ["profile.csv"] if n == 1 else [f"profile_{k}.csv" for k in range(n)]


def plot(result, path, images=()) -> None:
    """The data and the fitted profiles with the fit's 95 % band (top; an image's rings with
    their standard error bars), the residuals (bottom); for images, each image with its circle
    on the left."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    problem = result.problem
    if images:
        fig = plt.figure(figsize=(6.4 + 3.2 * len(images), 6.0))
        grid = fig.add_gridspec(2, len(images) + 2, height_ratios=(3, 1.3))
        for k, made in enumerate(images):
            _image_panel(fig.add_subplot(grid[:, k]), made, f"C{k}")
        top = fig.add_subplot(grid[0, len(images):])
        bottom = fig.add_subplot(grid[1, len(images):], sharex=top)
    else:
        fig, (top, bottom) = plt.subplots(2, 1, figsize=(6.4, 6.0), sharex=True, height_ratios=(3, 1.3))
    for k, made in enumerate(images):
        top.errorbar(made.profile.R, made.profile.intensity, yerr=made.columns["se"], fmt="none",
                     ecolor=f"C{k}", alpha=0.5, lw=0.8)
    band = model_band(result)
    for k, (p, model, s) in enumerate(zip(problem.profiles, problem.models, result.scales)):
        colour = f"C{k}"
        x = model.Q.tabulate_dof_coordinates()[:, 0]
        order = np.argsort(x)
        label = p.name + (f" ({p.radius_um:g} um)" if p.radius_um else "")
        top.plot(p.R, p.intensity, "o", ms=3, color=colour, label=label)
        top.plot(x[order], s * model.A.x.array[order], "-", color=colour, lw=1.2)
        at = np.argsort(p.R)
        mean, half = band[k]
        top.fill_between(p.R[at], (mean - half)[at], (mean + half)[at], color=colour, alpha=0.25, lw=0,
                         label="the fit's 95 % band" if k == 0 else None)
        A = problem.state(result.theta)[k][0]
        bottom.plot(p.R, p.intensity - s * A, "o", ms=3, color=colour)
    bottom.axhline(0.0, color="0.5", lw=0.8)
    top.set_ylabel("intensity (data), s A (fit)")
    bottom.set_ylabel("residual")
    bottom.set_xlabel("R (droplet radii)")
    top.set_title(", ".join(f"{n} = {v:.3g}" for n, v in result.estimates.items()), fontsize=9)
    top.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def model_band(result) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per droplet (s A at its data's radii, the half-width of its 95 % band): the parameters'
    and scales' covariance C carried to s A by its derivatives g (from the Jacobian's density
    rows, -J_i / sqrt(w_i)): 1.96 sqrt(g C g^T); nan where a point has no weight."""
    problem = result.problem
    J, C = problem.jacobian(result.theta), np.asarray(result.stats["covariance"], float)
    out, row = [], 0
    for p, (A, _, _), s in zip(problem.profiles, problem.state(result.theta), result.scales):
        rows = J[row:row + len(p.R)]
        row += len(p.R)
        w = np.sqrt(p.weight)
        with np.errstate(divide="ignore", invalid="ignore"):
            g = -rows / w[:, None]
            half = 1.96 * np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", g, C, g), 0.0))
        out.append((s * A, np.where(w > 0, half, np.nan)))
    return out


def _image_panel(ax, made, colour) -> None:
    """The image (its slice) with the fitted circle and the edge of the rings used."""
    d = made.droplet
    pixels = made.image.pixels if d.slice is None else made.image.pixels[d.slice]
    ax.imshow(pixels, cmap="gray", origin="upper")
    t = np.linspace(0.0, 2 * np.pi, 361)
    ax.plot(d.x + d.radius_px * np.cos(t), d.y + d.radius_px * np.sin(t), "-", color=colour, lw=1.0)
    inner = d.radius_px * float(made.profile.R.max())
    ax.plot(d.x + inner * np.cos(t), d.y + inner * np.sin(t), ":", color=colour, lw=0.8)
    ax.plot([d.x], [d.y], "+", color=colour)
    ax.set_title(f"{made.image.name}" + (f", slice {d.slice}" if d.slice is not None else ""), fontsize=8)
    ax.set_xticks([])
    ax.set_yticks([])


def plot_velocity(result, path) -> None:
    """The measured velocity profiles and the fitted steady V."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    problem = result.problem
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    for k, (v, model) in enumerate(zip(problem.velocities, problem.models)):
        if v is None:
            continue
        x = model.V.function_space.tabulate_dof_coordinates()[:, 0]
        order = np.argsort(x)
        ax.plot(v.R, v.intensity, "o", ms=3, color=f"C{k}", label=f"{v.name} (measured)")
        ax.plot(x[order], model.V.x.array[order], "-", color=f"C{k}", lw=1.2, label="fitted steady V")
    ax.axhline(0.0, color="0.5", lw=0.8)
    _finish(fig, ax, "R (droplet radii)", "V (the model's units)", path)


def plot_recovery(result, path) -> None:
    """The measured FRAP recovery and the fitted state's."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    problem = result.problem
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    for k, (c, f) in enumerate(zip(problem.recoveries, problem.recovered(result.theta))):
        if c is None or f is None:
            continue
        ax.plot(c.t, c.F, "o", ms=3, color=f"C{k}", label=f"{c.name} (measured)")
        ax.plot(c.t, f[0], "-", color=f"C{k}", lw=1.2,
                label=f"fitted: {c.region[0]:g} < R < {c.region[1]:g} bleached")
    _finish(fig, ax, "T since the bleach (1 / lambda)", "recovery F", path)


def _finish(fig, ax, xlabel, ylabel, path) -> None:
    import matplotlib.pyplot as plt

    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
