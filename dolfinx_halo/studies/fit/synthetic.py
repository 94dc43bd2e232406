"""Synthetic profiles: the steady density of known parameters, scaled and with
noise, sampled like a measured profile, and a velocity profile and a FRAP recovery
alike (the fit's own checks, on a mesh other than the fit's)."""

from dataclasses import replace
from typing import Any

import numpy as np
from mpi4py import MPI

from ...case import Case
from ...io import progress
from ...simulation import run
from ...solvers import SolverError
from ...units import V0_at_radius
from .problem import interpolation_matrix
from .profiles import Profile
from .recovery import Recovery
from .. import frap


def steady_model(params, geometry="sphere", cells=800) -> Any:
    """The Model (this process's) holding the steady state of ``params`` on ``cells`` cells."""
    case = Case(geometry=geometry, cells=cells, steady=True, params=params, stability=False, diagnose=False,
                from_start=False)
    with progress.silenced():
        result = run(case, comm=MPI.COMM_SELF, log=lambda *a, **k: None)
    if not result.steady:
        raise SolverError(f"no steady state for the synthetic data: {result.status}")
    return result.model


def synthetic_profile(params, geometry="sphere", points=60, noise=0.03, scale=1.0, seed=0, cells=800,
                      radius_um=None, name="synthetic", model="additive", offset=0.0) -> Profile:
    """A Profile of ``points`` radii evenly spaced on [0, 1] (r in micrometres if
    ``radius_um``), weights 1, A the steady state of ``params`` on ``cells`` cells (V0 is
    the droplet's own), seeded noise of the ``model``: 'additive', intensity = scale A +
    noise scale max(A) N(0, 1) (of one size everywhere); 'proportional', scale A (1 + noise
    N(0, 1)); 'poisson', counts of mean scale A + ``offset`` less the offset (the profile's)."""
    solved = steady_model(params, geometry, cells)
    R = np.linspace(0.0, 1.0, points)
    A = interpolation_matrix(solved.Q.tabulate_dof_coordinates()[:, 0], R) @ solved.A.x.array
    rng = np.random.default_rng(seed)
    if model == "poisson":
        intensity = rng.poisson(scale * A + offset).astype(float) - offset
    elif model == "proportional":
        intensity = scale * A * (1.0 + noise * rng.standard_normal(points))
    else:
        intensity = scale * A + noise * scale * np.max(A) * rng.standard_normal(points)
    return Profile(R=R, intensity=intensity, weight=np.ones(points), radius_um=radius_um, name=name,
                   offset=offset if model == "poisson" else 0.0)


def droplets(params, radii_um, reference_um=None, **options) -> list[Profile]:
    """Synthetic profiles of droplets of ``radii_um`` sharing v0 / lambda: V0 of
    ``params`` is that of a droplet of radius ``reference_um`` (default the first),
    droplet k's is V0 reference / r_k; each its own seed (seed + k)."""
    reference_um = reference_um or radii_um[0]
    seed = options.pop("seed", 0)
    return [synthetic_profile(replace(params, V0=V0_at_radius(params.V0, r, reference_um)), radius_um=r, seed=seed + k,
                              name=f"droplet_{r:g}um", **options) for k, r in enumerate(radii_um)]


def synthetic_image(density, shape=(256, 256), centre=(121.3, 134.7), radius_px=90.0, psf_px=1.5,
                    background=100.0, scale=1000.0, noise="poisson", level=0.03, seed=0, supersample=4,
                    z=0.0) -> np.ndarray:
    """A confocal section of a droplet: ``density`` (a function of R in droplet radii) on the plane
    at height ``z`` (droplet radii) from the equator, on pixels of ``shape`` (rows, columns),
    centre (x, y) in pixels, each pixel the mean of ``supersample``^2 points, blurred by a Gaussian
    point spread of ``psf_px``, times ``scale`` on ``background``; noise 'poisson' (photon counts),
    'proportional' (``level`` times the signal), 'additive' (``level`` times scale) or None."""
    from scipy import ndimage

    n = supersample
    offsets = (np.arange(n) + 0.5) / n - 0.5
    yy, xx = np.indices(shape, dtype=float)
    signal = np.zeros(shape)
    for dy in offsets:
        for dx in offsets:
            rho2 = ((xx + dx - centre[0]) ** 2 + (yy + dy - centre[1]) ** 2) / radius_px ** 2 + z ** 2
            inside = rho2 <= 1.0
            signal[inside] += density(np.sqrt(rho2[inside]))
    signal = ndimage.gaussian_filter(signal / n ** 2, psf_px) * scale + background
    rng = np.random.default_rng(seed)
    if noise == "poisson":
        return rng.poisson(signal).astype(float)
    if noise == "proportional":
        return signal * (1.0 + level * rng.standard_normal(shape))
    if noise == "additive":
        return signal + level * scale * rng.standard_normal(shape)
    return signal


def synthetic_velocity(params, geometry="sphere", points=30, noise=0.03, seed=0, cells=800) -> Profile:
    """A velocity profile (the Profile's intensity is V, in the model's units) of ``points`` radii
    on (0, 1], the steady V of ``params`` plus noise V0 ``noise`` N(0, 1) (seeded)."""
    solved = steady_model(params, geometry, cells)
    R = np.linspace(1.0 / points, 1.0, points)
    nodes = solved.V.function_space.tabulate_dof_coordinates()[:, 0]
    V = interpolation_matrix(nodes, R) @ solved.V.x.array
    rng = np.random.default_rng(seed)
    return Profile(R=R, intensity=V + noise * params.V0 * rng.standard_normal(points), weight=np.ones(points),
                   name="velocity")


def synthetic_recovery(params, region, geometry: str = "sphere", points: int = 40, noise: float = 0.02,
                       seed: int = 0, cells: int = 800, t_max: float | None = None) -> Recovery:
    """A recovery curve of ``region`` at ``points`` times on (0, t_max] (default 3 / Gamma) from
    the steady state on ``cells`` cells, plus seeded Gaussian noise of sd ``noise`` (absolute: F
    runs from 0 to 1)."""
    m = steady_model(params, geometry, cells)
    t = np.linspace(0.0, t_max or 3.0 / params.Gamma, points + 1)[1:]
    R, R_V = m.Q.tabulate_dof_coordinates()[:, 0], m.V.function_space.tabulate_dof_coordinates()[:, 0]
    F = frap.recovery(R, m.A.x.array, R_V, m.V.x.array, m.geometry.dim, params.Gamma, region, t)
    F = F + np.random.default_rng(seed).normal(0.0, noise, len(t))
    return Recovery(t, F, np.ones(len(t)), (float(region[0]), float(region[1])), "synthetic recovery")
