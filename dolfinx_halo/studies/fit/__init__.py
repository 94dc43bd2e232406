"""Fit the model's parameters to measured radial profiles, with their
uncertainties and a verdict on what the data determine.

    from dolfinx_halo.studies.fit import fit, read_profile
    result = fit([read_profile("droplet.csv")], "sphere", ["Gamma", "V0", "alpha"])
    result.estimates, result.standard_errors, result.words

A FRAP recovery curve (:mod:`.recovery`) and a velocity profile can be fitted with the density.
A profile can also be made from a microscope image (:mod:`.image`: the droplet found, the
azimuthal average, the background subtracted): ``profile_images(["droplet.tif"])``.

The least-squares problem (:mod:`.problem`: steady states by Newton, exact
sensitivities), its search from several starts (:mod:`.search`), the
Gauss-Newton statistics and verdicts (:mod:`.statistics`), an optional
parametric bootstrap of the standard errors (:func:`bootstrap`) and the files
(:mod:`.report`). Every rank computes the same fit on its own process
(radial problems are small); rank 0 writes.
"""

from .image import ImageProfile, image_profile, profile_images, read_image  # noqa: F401
from .profiles import read_velocity  # noqa: F401
from .recovery import Recovery, read_recovery  # noqa: F401
from .synthetic import synthetic_recovery  # noqa: F401
from .study import CELLS, FITTABLE, FitResult, Profile, bootstrap, check_request, droplets, fit, read_profile, synthetic_profile, write_profile  # noqa: F401

__all__ = ["FITTABLE", "FitResult", "ImageProfile", "Profile", "Recovery", "bootstrap", "droplets", "fit", "image_profile",
           "profile_images", "read_image", "read_profile", "read_recovery", "read_velocity", "synthetic_profile",
           "synthetic_recovery", "write_profile"]
