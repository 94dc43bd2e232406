"""Synthetic profiles: the steady density of known parameters, scaled and with
noise, sampled like a measured profile (the fit's own checks, on a mesh other
than the fit's)."""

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


def synthetic_profile(params, geometry="sphere", points=60, noise=0.03, scale=1.0, seed=0, cells=800,
                      radius_um=None, name="synthetic") -> Profile:
    """A Profile of ``points`` radii evenly spaced on [0, 1] (r in micrometres if
    ``radius_um``), intensity = scale A + noise scale max(A) N(0, 1) (noise of the
    same size at every point, seeded), weights 1; A the steady state of
    ``params`` on ``cells`` cells (V0 is the droplet's own)."""
    case = Case(geometry=geometry, cells=cells, steady=True, params=params, stability=False, diagnose=False,
                from_start=False)
    with progress.silenced():
        result = run(case, comm=MPI.COMM_SELF, log=lambda *a, **k: None)
    if not result.steady:
        raise SolverError(f"no steady state for the synthetic profile: {result.status}")
    model: Any = result.model
    R = np.linspace(0.0, 1.0, points)
    A = interpolation_matrix(model.Q.tabulate_dof_coordinates()[:, 0], R) @ model.A.x.array
    rng = np.random.default_rng(seed)
    intensity = scale * A + noise * scale * np.max(A) * rng.standard_normal(points)
    return Profile(R=R, intensity=intensity, weight=np.ones(points), radius_um=radius_um, name=name)


def droplets(params, radii_um, reference_um=None, **options) -> list[Profile]:
    """Synthetic profiles of droplets of ``radii_um`` sharing v0 / lambda: V0 of
    ``params`` is that of a droplet of radius ``reference_um`` (default the first),
    droplet k's is V0 reference / r_k; each its own seed (seed + k)."""
    reference_um = reference_um or radii_um[0]
    seed = options.pop("seed", 0)
    return [synthetic_profile(replace(params, V0=V0_at_radius(params.V0, r, reference_um)), radius_um=r, seed=seed + k,
                              name=f"droplet_{r:g}um", **options) for k, r in enumerate(radii_um)]
