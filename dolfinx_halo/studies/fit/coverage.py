"""How often the fit's 95 % intervals cover the truth: synthetic confocal images of known
parameters (the sphere's steady A on its equatorial section; a droplet of RADIUS_PX pixels off
the image's centre by up to OFFSET_PX, blurred by a Gaussian point spread of PSF_PX, on a
background, with Poisson, proportional or additive noise), each made into a profile
(:mod:`.image`) and fitted with the noise model it was made with; each replicate a job of the
scheduler."""

import time
from dataclasses import replace
from typing import Any

import numpy as np
from mpi4py import MPI

from ...io import progress
from ...parameters import Parameters
from ...schedule import map_jobs
from ...solvers import SolverError
from .image import image_profile
from .imagefile import Image
from .study import fit
from .synthetic import steady_model, synthetic_image

#: the synthetic droplet: radius, how far off the image's centre, point spread (pixels), image size
RADIUS_PX, OFFSET_PX, PSF_PX, SHAPE = 90.0, 10.0, 1.5, (256, 256)
#: the signal at A = 1 and the background (photon counts for Poisson noise: ~3 % a pixel at A = 1)
SCALE, BACKGROUND = 1000.0, 50.0


def steady_density(truth, cells=400) -> Any:
    """R -> A of the sphere's steady state at ``truth`` (linear between the nodes)."""
    model = steady_model(truth, "sphere", cells)
    x = model.Q.tabulate_dof_coordinates()[:, 0]
    order = np.argsort(x)
    r, A = x[order], model.A.x.array[order].copy()
    return lambda R: np.interp(R, r, A)


def coverage(truth, replicates=100, noise="poisson", level=0.03, names=("Gamma", "V0", "alpha"), seed=0,
             cells=100, comm=MPI.COMM_WORLD) -> dict[str, Any]:
    """Fit ``replicates`` synthetic images of ``truth`` (see the module docstring; replicate k
    seeded (seed, k): its centre and its noise) with ``noise`` their noise model, the other
    parameters at the truth's (the fitted ones start from the model's defaults); returns
    {'covered' {name: fraction of the fitted replicates whose 95 % interval holds the truth},
    'fitted', 'failed', 'rows' (each replicate's estimates, intervals, z-scores), 'wall_s'}."""
    wall0 = time.perf_counter()
    density = steady_density(truth)
    fixed = replace(truth, **{n: getattr(Parameters(), n) for n in names})  # the fitted ones start at the defaults

    def replicate(k) -> dict[str, Any] | None:
        rng = np.random.default_rng([seed, k])
        centre = (SHAPE[1] / 2 + rng.uniform(-OFFSET_PX, OFFSET_PX), SHAPE[0] / 2 + rng.uniform(-OFFSET_PX, OFFSET_PX))
        pixels = synthetic_image(density, shape=SHAPE, centre=centre, radius_px=RADIUS_PX, psf_px=PSF_PX,
                                 background=BACKGROUND, scale=SCALE, noise=noise, level=level,
                                 seed=int(rng.integers(2 ** 31)))
        profile, _, _ = image_profile(Image(pixels=pixels, pixel_um=None, maximum=None, name=f"replicate_{k}"))
        try:
            result = fit([profile], "sphere", list(names), fixed, cells=cells, starts=1, noise=noise)
        except SolverError:
            return None
        wide = result.intervals_95 or {}
        row = {"replicate": k, "estimates": result.estimates, "standard_errors": result.standard_errors,
               "interval_95": {n: [wide[n]["low"], wide[n]["high"]] for n in wide}}
        row["covers"] = {n: (lo is None or lo <= getattr(truth, n)) and (hi is None or getattr(truth, n) <= hi)
                         for n, (lo, hi) in row["interval_95"].items()}
        row["z"] = {n: (result.estimates[n] - getattr(truth, n)) / result.standard_errors[n]
                    if result.standard_errors[n] else None for n in names}
        return row

    with progress.silenced():
        rows = map_jobs(replicate, list(range(replicates)), comm)
    done = [r for r in rows if r is not None and len(r["covers"]) == len(names)]
    return {"truth": {n: getattr(truth, n) for n in names}, "noise": noise, "level": level,
            "replicates": replicates, "fitted": len(done), "failed": replicates - len(done),
            "covered": {n: float(np.mean([r["covers"][n] for r in done])) if done else None for n in names},
            "rows": rows, "wall_s": time.perf_counter() - wall0}
