"""From a microscope image to a radial profile (issue 41, item 1): the droplet found on
synthetic confocal sections (off-centre, blurred, on a background, with noise), the profile
against the density it was drawn from, TIFF pixel sizes and z-stacks, bad images refused in one
line, and `fit --image` writing the profile that `fit --profile` then fits alike."""

import json
import time

import numpy as np
import pytest
from mpi4py import MPI
from PIL import Image as PILImage

from conftest import run_main
from dolfinx_halo.exact import density_alpha0
from dolfinx_halo.studies.fit import image_profile, profile_images, read_image, read_profile
from dolfinx_halo.studies.fit.imagefile import Image
from dolfinx_halo.studies.fit.synthetic import synthetic_image

pytestmark = pytest.mark.one_process(reason="numpy and files, one process each")


def density(R):
    """The alpha = 0 steady density of Gamma 3.1, V0 0.8 in the sphere (A = R^0.875)."""
    return density_alpha0(np.asarray(R), 3.1, 0.8, 0.0, 3)


def _png(path, pixels):
    PILImage.fromarray(np.clip(pixels, 0, 65535).astype(np.uint16)).save(path)
    return path


def test_the_droplet_is_found_and_its_profile_is_the_density():
    """Noise-free, blurred by a Gaussian of 1.5 px: centre (121.3, 134.7) and radius 90 px found
    within 0.02 and 0.1 px (measured 0.002 and 0.010: the radius from a blurred ramp fitted at the
    edge); away from the centre's cusp (which the point spread blurs) the rings match the density
    within 0.002 of its range (measured 0.0016, at R = 0.949)."""
    pixels = synthetic_image(density, noise=None)
    profile, drop, columns = image_profile(Image(pixels=pixels, pixel_um=0.2, maximum=None, name="s.tif"))
    assert abs(drop.x - 121.3) < 0.02 and abs(drop.y - 134.7) < 0.02 and abs(drop.radius_px - 90.0) < 0.1, drop
    # the Gaussian of 1.5 px and the pixel's width: s = (1.5^2 + 1/12)^(1/2), width 1.349 s = 2.06
    assert abs(drop.background - 100.0) < 1e-9 and 1.95 < drop.edge_width_px < 2.15
    assert np.isclose(profile.radius_um, 0.2 * drop.radius_px) and 0.94 < profile.R.max() < 0.96
    away = profile.R > 0.1
    error = columns["intensity"] / 1000.0 - density(profile.R)
    assert np.max(abs(error[away])) < 0.002, np.max(abs(error[away]))


@pytest.mark.parametrize("noise", ["poisson", "proportional", "additive"])
def test_a_noisy_image_gives_the_density_within_its_standard_errors(noise):
    """The rings' standard errors (from the pixels' scatter) describe their error beyond R = 0.1:
    rms z 0.91, 1.04, 1.01 measured; the centre found within 0.05 px (measured 0.008); the weights
    are the rings' pixel counts, not the scatter."""
    pixels = synthetic_image(density, noise=noise, seed=1)
    profile, drop, columns = image_profile(Image(pixels=pixels, pixel_um=None, maximum=None, name="s.png"))
    assert abs(drop.x - 121.3) < 0.05 and abs(drop.y - 134.7) < 0.05 and abs(drop.radius_px - 90.0) < 0.2, drop
    away = profile.R > 0.1
    z = (columns["intensity"] - 1000.0 * density(profile.R)) / columns["se"]
    assert np.sqrt(np.mean(z[away] ** 2)) < 1.3
    assert np.array_equal(profile.weight, columns["pixels"])


def test_a_512_pixel_image_gives_its_profile_in_under_2_s():
    pixels = synthetic_image(density, shape=(512, 512), centre=(250.5, 262.2), radius_px=200.0, seed=2)
    t0 = time.perf_counter()
    profile, drop, _ = image_profile(Image(pixels=pixels, pixel_um=None, maximum=None, name="big.png"))
    wall = time.perf_counter() - t0
    assert wall < 2.0 and abs(drop.radius_px - 200.0) < 0.2 and profile.radius_um is None, (wall, drop)


def test_tiff_pixel_sizes_and_the_equator_of_a_stack(tmp_path):
    """ImageJ's resolution and unit, OME's PhysicalSizeX (in nm), and a 21-slice stack of the
    sphere's sections (z from -0.9 to 0.9 radii) whose middle slice is the equator."""
    import tifffile

    plane = synthetic_image(density, seed=3).astype(np.uint16)
    tifffile.imwrite(tmp_path / "ij.tif", plane, imagej=True, resolution=(1 / 0.25, 1 / 0.25),
                     metadata={"unit": "micron"})
    assert np.isclose(read_image(tmp_path / "ij.tif").pixel_um, 0.25)
    tifffile.imwrite(tmp_path / "ome.tif", plane, ome=True, metadata={"PhysicalSizeX": 120.0,
                                                                     "PhysicalSizeXUnit": "nm"})
    assert np.isclose(read_image(tmp_path / "ome.tif").pixel_um, 0.12)
    stack = np.array([synthetic_image(density, seed=k, z=z) for k, z in enumerate(np.linspace(-0.9, 0.9, 21))])
    tifffile.imwrite(tmp_path / "stack.tif", stack.astype(np.uint16), imagej=True,
                     resolution=(1 / 0.2, 1 / 0.2), metadata={"unit": "um", "axes": "ZYX"})
    (made,) = profile_images([tmp_path / "stack.tif"])
    assert made.droplet.slice == 10 and "slice 10 of 21" in made.droplet.words and made.droplet.height < 0.005
    assert abs(made.droplet.radius_px - 90.0) < 0.1 and np.isclose(made.profile.radius_um, 0.2 * made.droplet.radius_px)


@pytest.mark.parametrize("case, words", [
    ("uniform", "no droplet"),
    ("not_a_tiff", "not a TIFF this reads"),
    ("cut", "cut by the image's edge"),
    ("saturated", "saturated"),
    ("two_without_sizes", "give --radius for each image"),
    ("background_without_image", "--background is for --image"),
])
def test_a_bad_image_is_one_line_and_exit_2(tmp_path, case, words):
    good = _png(tmp_path / "good.png", synthetic_image(density, seed=5))
    if case == "uniform":
        args = ["--image", _png(tmp_path / "flat.png", np.full((128, 128), 300.0))]
    elif case == "not_a_tiff":
        (tmp_path / "junk.tif").write_bytes(b"x")
        args = ["--image", tmp_path / "junk.tif"]
    elif case == "cut":
        args = ["--image", _png(tmp_path / "cut.png", synthetic_image(density, centre=(40.0, 128.0), seed=5))]
    elif case == "saturated":
        hot = np.clip(synthetic_image(density, scale=400.0, background=10.0, seed=5), 0, 255).astype(np.uint8)
        PILImage.fromarray(hot).save(tmp_path / "hot.png")
        args = ["--image", tmp_path / "hot.png"]
    elif case == "two_without_sizes":
        args = ["--image", good, "--image", good]
    else:
        args = ["--profile", tmp_path / "p.csv", "--background", "3"]
    status, out, err = run_main("fit", *map(str, args), "--out", str(tmp_path / "f"))
    lines = err.strip().splitlines()
    assert status == 2 and len(lines) == 1 and words in lines[0], err
    assert not (tmp_path / "f").exists()


@pytest.mark.serial
def test_fit_image_writes_the_profile_that_fit_profile_fits_alike(tmp_path):
    """`fit --image` on a PNG (no pixel size: r in droplet radii) of the steady density of alpha
    0.15, Gamma 3.1, V0 0.8 (400 cells; 3 % additive noise, seed 3) writes profile.csv and the
    image's record in fit.json; `fit --profile` on that file gives the same estimates to the last
    digit. The truth within 3 standard errors (measured 0.12, 0.08, 0.05 with the blur fitted;
    one seed: coverage is the statistics' own study)."""
    from dolfinx_halo import Case, Parameters, run
    from dolfinx_halo.io import progress

    truth = Parameters(alpha=0.15, Gamma=3.1, V0=0.8, M=0.0, B=0.0)
    with progress.silenced():
        result = run(Case(geometry="sphere", cells=400, steady=True, params=truth, stability=False, diagnose=False,
                          from_start=False), comm=MPI.COMM_SELF, log=lambda *a, **k: None)
    x = result.model.Q.tabulate_dof_coordinates()[:, 0]
    order = np.argsort(x)
    steady = (lambda R: np.interp(R, x[order], result.model.A.x.array[order]))
    path = _png(tmp_path / "drop.png", synthetic_image(steady, scale=400.0, background=50.0, noise="additive",
                                                         seed=3))
    args = ["--fit", "Gamma,V0,alpha", "--fix", "M=0,B=0", "--cells", "100", "--starts", "1", "-q"]
    assert run_main("fit", "--image", str(path), *args, "--out", str(tmp_path / "a"))[0] == 0
    first = json.loads((tmp_path / "a" / "fit.json").read_text())
    (record,) = first["images"]
    assert record["profile"] == "profile.csv" and record["slice"] is None and abs(record["radius_px"] - 90) < 0.2
    again = read_profile(tmp_path / "a" / "profile.csv")
    (made,) = profile_images([path])
    assert np.array_equal(again.R, made.profile.R) and np.array_equal(again.intensity, made.profile.intensity)
    assert again.offset == made.profile.offset == made.droplet.background and again.blur == made.profile.blur > 0
    assert run_main("fit", "--profile", str(tmp_path / "a" / "profile.csv"), *args, "--out", str(tmp_path / "b"))[0] == 0
    second = json.loads((tmp_path / "b" / "fit.json").read_text())
    assert first["estimates"] == second["estimates"]
    for name in ("Gamma", "V0", "alpha"):
        off = abs(first["estimates"][name] - getattr(truth, name)) / first["standard_errors"][name]
        assert off < 3.0, (name, first["estimates"], first["standard_errors"])
    assert (tmp_path / "a" / "fit.png").stat().st_size > 10_000


@pytest.mark.slow
def test_the_optics_blur_is_fitted_not_mistaken_for_the_density():
    """A noise-free section of the steady density of alpha 0.15, Gamma 3.1, V0 0.8 blurred by a
    Gaussian of 1.5 px (90 px radius): the blur measured from the edge and applied to the model
    gives Gamma, V0, alpha within 0.2 % (measured -0.06 %, -0.06 %, +0.03 %); the model unblurred,
    Gamma came out 2.8 % low (3.013)."""
    from dataclasses import replace

    from dolfinx_halo import Parameters
    from dolfinx_halo.studies.fit import fit
    from dolfinx_halo.studies.fit.coverage import steady_density

    truth = Parameters(alpha=0.15, Gamma=3.1, V0=0.8, M=0.0, B=0.0)
    pixels = synthetic_image(steady_density(truth), noise=None, scale=1000.0, background=50.0)
    profile, drop, _ = image_profile(Image(pixels=pixels, pixel_um=None, maximum=None, name="blurred.png"))
    assert abs(profile.blur * drop.radius_px - 1.528) < 0.01  # (1.5^2 + 1/12)^(1/2): the pixel's width too
    start = replace(truth, Gamma=2.5, V0=1.0, alpha=0.1)
    result = fit([profile], "sphere", ["Gamma", "V0", "alpha"], start, cells=100, starts=1, profile_intervals=False)
    for name, value in result.estimates.items():
        assert abs(value / getattr(truth, name) - 1) < 0.002, (name, value)


@pytest.mark.slow
def test_a_stack_whose_sections_miss_the_equator_is_fitted_on_its_own_section():
    """20 noise-free slices from z = -0.95 to 0.95 radii: the largest sections are 0.05 radii off
    the equator. The sections' radii place the chosen one at 0.0500 (within 0.003) and the fit
    takes the model on that section: Gamma, V0, alpha within 0.2 % (measured -0.05 %, -0.05 %,
    +0.03 %; taken as the equator, a Poisson stack so gave Gamma 2.669 for 3.1)."""
    from dataclasses import replace

    from dolfinx_halo import Parameters
    from dolfinx_halo.studies.fit import fit
    from dolfinx_halo.studies.fit.coverage import steady_density

    truth = Parameters(alpha=0.15, Gamma=3.1, V0=0.8, M=0.0, B=0.0)
    steady = steady_density(truth)
    stack = np.array([synthetic_image(steady, noise=None, z=z, scale=1000.0, background=50.0)
                      for z in np.linspace(-0.95, 0.95, 20)])
    profile, drop, _ = image_profile(Image(pixels=stack, pixel_um=None, maximum=None, name="stack.tif"))
    assert drop.slice in (9, 10) and abs(drop.height - 0.05) < 0.003 and profile.height == drop.height
    assert abs(drop.radius_px / np.sqrt(1 - drop.height ** 2) - 90.0) < 0.1  # the droplet's radius, not the section's
    start = replace(truth, Gamma=2.5, V0=1.0, alpha=0.1)
    result = fit([profile], "sphere", ["Gamma", "V0", "alpha"], start, cells=100, starts=1, profile_intervals=False)
    for name, value in result.estimates.items():
        assert abs(value / getattr(truth, name) - 1) < 0.002, (name, value)
