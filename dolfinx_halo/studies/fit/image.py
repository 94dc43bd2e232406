"""A droplet's radial profile from a microscope image (read by :mod:`.imagefile`).

The droplet: the image smoothed (a Gaussian of SMOOTH_PX), thresholded between background
and inside (Otsu's threshold), the largest connected region with its holes filled (a halo's
dim core is inside it), its centre from a least-squares circle (Kasa's algebraic fit)
through the region's edge pixels, and its radius and the optics' blur from the azimuthal
average of the raw image near the edge: first where it crosses half-way from the background to
the inside's value, then by least squares of a linear ramp inside, nothing outside, blurred by a
Gaussian (the edge of a blurred droplet whose density still changes toward its edge). A z-stack:
the slice whose region is largest, its height from the droplet's centre placed by the sections'
radii (the model is then taken on that section, not on the equator).

The profile: the pixels inside the circle averaged over rings of one pixel's width (R the mean
r / radius of the ring's pixels), minus the background (the median of the pixels beyond
BACKGROUND_GAP radii, or given); per ring the standard error of the mean from the pixels'
scatter (column 'se') and the weight its pixel count (under additive pixel noise the variance
of a ring's mean is sigma^2 / n: the weight comes from the counts, never from the noisy
scatter). Rings within EDGE_WIDTHS edge widths of the edge (the optics' blur, measured as the
25-75 % distance of the edge) are left out: there the image is the blur of the edge. The
profile carries the blur (the edge width over 1.349, the 25-75 % width of a Gaussian-blurred
step, in droplet radii) and the background: the fit blurs the model alike (:mod:`.sampling`)
and Poisson noise counts the background's photons."""

import os
from dataclasses import dataclass

import numpy as np

from .imagefile import Image, read_image
from .profiles import Profile
from .sampling import STEP_WIDTH

#: the smoothing (pixels) before the threshold; the fewest pixels a droplet covers
SMOOTH_PX, MIN_PIXELS = 2.0, 80
#: background: pixels beyond this many radii from the centre (a ring's worth at least)
BACKGROUND_GAP = 1.15
#: rings within this many edge widths of the edge are left out (the blur)
EDGE_WIDTHS = 2.0
#: saturated: more than this fraction of the droplet's pixels at the detector's maximum
SATURATED = 0.005
#: the fewest pixels in a ring
RING_PIXELS = 3
#: the edge is refined within this many standard deviations of the point spread (a blurred ramp)
EDGE_WINDOW = 5.0
#: a stack's sections that place its equator: those of at least this fraction of the largest's area
SECTIONS = 0.5


@dataclass(frozen=True)
class Droplet:
    """Where the droplet is (pixels: x the column, y the row), its radius in pixels, the
    background subtracted, the edge's width (pixels), the slice of a stack and its height from the
    droplet's centre (droplet radii; 0 for one image), and how each was chosen (words). The radius
    is the section's: the droplet's is radius_px / sqrt(1 - height^2)."""

    x: float
    y: float
    radius_px: float
    background: float
    edge_width_px: float
    slice: int | None
    height: float
    words: str


def otsu(values) -> float:
    """Otsu's threshold of ``values`` (256 bins): the split that maximises the between-class variance."""
    counts, edges = np.histogram(values, bins=256)
    mids = 0.5 * (edges[1:] + edges[:-1])
    w0 = np.cumsum(counts)
    w1 = w0[-1] - w0
    m0 = np.cumsum(counts * mids) / np.maximum(w0, 1)
    m1 = (np.sum(counts * mids) - np.cumsum(counts * mids)) / np.maximum(w1, 1)
    return float(mids[int(np.argmax(w0 * w1 * (m0 - m1) ** 2))])


def _region(pixels, name):
    """The droplet's region (a boolean mask) of one slice, or ValueError."""
    from scipy import ndimage

    smooth = ndimage.gaussian_filter(pixels, SMOOTH_PX)
    if np.ptp(smooth) <= 1e-12 * max(1.0, float(np.max(np.abs(smooth)))):
        raise ValueError(f"{name}: no droplet (the image is uniform)")
    labels, n = ndimage.label(smooth > otsu(smooth))
    if n == 0:
        raise ValueError(f"{name}: no droplet (nothing brighter than the background)")
    sizes = ndimage.sum(np.ones_like(pixels), labels, index=np.arange(1, n + 1))
    mask = ndimage.binary_fill_holes(labels == 1 + int(np.argmax(sizes)))
    if mask.sum() < MIN_PIXELS or mask.mean() > 0.8:
        raise ValueError(f"{name}: no droplet (a bright region of {int(mask.sum())} pixels in "
                         f"{mask.size}: a droplet is a disk inside the image, of {MIN_PIXELS} pixels at least)")
    return mask


def _circle(mask) -> tuple[float, float, float]:
    """(x, y, r) of the least-squares circle through the region's edge pixels (Kasa's fit)."""
    from scipy import ndimage

    edge = mask & ~ndimage.binary_erosion(mask)
    y, x = np.nonzero(edge)
    design = np.column_stack([x, y, np.ones_like(x)]).astype(float)
    (D, E, F), *_ = np.linalg.lstsq(design, (x ** 2 + y ** 2).astype(float), rcond=None)
    cx, cy = D / 2.0, E / 2.0
    return float(cx), float(cy), float(np.sqrt(F + cx ** 2 + cy ** 2))


def equator(stack, name) -> tuple[int, float, str]:
    """(k, height, words): the slice of a z-stack whose droplet region is largest, and its height
    from the droplet's centre in droplet radii, from the sections' radii r_k (their regions'
    areas): r_k^2 = R^2 - (k - k0)^2 dz^2 fitted over the slices whose section is at least
    SECTIONS of the largest (0, and said, with fewer than three)."""
    areas = []
    for k, plane in enumerate(stack):
        try:
            areas.append(float(_region(plane, name).sum()))
        except ValueError:
            areas.append(0.0)
    k = int(np.argmax(areas))
    if areas[k] == 0.0:
        raise ValueError(f"{name}: no droplet in any of its {len(stack)} slices")
    a = np.array(areas)
    used = np.flatnonzero(a >= SECTIONS * a[k])
    words = f"slice {k} of {len(stack)} (the largest droplet section, {areas[k]:.0f} pixels)"
    if len(used) < 3:
        return k, 0.0, words + ": taken as the equator (fewer than 3 sections to place it)"
    c2, c1, c0 = np.polyfit(used, a[used] / np.pi, 2)
    if c2 >= 0:
        return k, 0.0, words + ": taken as the equator (the sections' radii do not curve)"
    k0, R2 = -c1 / (2 * c2), c0 - c1 ** 2 / (4 * c2)
    height = float(min(abs(k - k0) * np.sqrt(-c2) / np.sqrt(R2), 0.5))
    return k, height, words + (f": {height:.3f} droplet radii from the centre (the sections' radii place it "
                               f"at slice {k0:.2f}, {np.sqrt(-c2):.2f} px a slice)")


def _ring_means(pixels, x, y, step):
    """(r in pixels, mean) of the azimuthal average about (x, y) in rings of ``step`` pixels."""
    yy, xx = np.indices(pixels.shape)
    r = np.hypot(xx - x, yy - y).ravel()
    k = (r / step).astype(int)
    n = np.bincount(k)
    total = np.bincount(k, weights=pixels.ravel())
    keep = n > 0
    return (np.arange(len(n))[keep] + 0.5) * step, total[keep] / n[keep]


def find_droplet(image, background=None) -> Droplet:
    """The droplet of ``image`` (its equatorial slice for a stack); ValueError (one line)
    for an image with no droplet, a droplet cut by the image's edge, or a saturated one."""
    name = image.name
    k, height, words = (None, 0.0, "the image (taken as the equatorial section)") if image.pixels.ndim == 2 \
        else equator(image.pixels, name)
    pixels = image.pixels if k is None else image.pixels[k]
    mask = _region(pixels, name)
    x, y, r0 = _circle(mask)
    ny, nx = pixels.shape
    if mask[0, :].any() or mask[-1, :].any() or mask[:, 0].any() or mask[:, -1].any() \
            or min(x - r0, y - r0, nx - 1 - x - r0, ny - 1 - y - r0) < 1.0:
        raise ValueError(f"{name}: the droplet (centre {x:.1f}, {y:.1f}, radius {r0:.1f} pixels) is cut by the "
                         f"image's edge ({nx} x {ny} pixels): a profile needs the whole droplet")
    if image.maximum is not None:
        at_max = np.mean(pixels[mask] >= image.maximum)
        if at_max > SATURATED:
            raise ValueError(f"{name}: saturated ({100 * at_max:.1f} % of the droplet's pixels at the detector's "
                             f"maximum {image.maximum:g}): the density is clipped there; image with less gain")
    if background is None:
        yy, xx = np.indices(pixels.shape)
        outside = np.hypot(xx - x, yy - y) > BACKGROUND_GAP * r0 + 2 * SMOOTH_PX
        if outside.sum() < MIN_PIXELS:
            raise ValueError(f"{name}: too little background around the droplet ({int(outside.sum())} pixels "
                             f"beyond {BACKGROUND_GAP} radii); give --background")
        background = float(np.median(pixels[outside]))
    radius, width = _edge(pixels, x, y, r0, background)
    return Droplet(x=x, y=y, radius_px=radius, background=float(background), edge_width_px=width, slice=k,
                   height=height, words=f"{words}: centre ({x:.2f}, {y:.2f}) px, radius {radius:.2f} px, edge width "
                         f"{width:.2f} px, background {background:.4g}")


def _edge(pixels, x, y, r0, background) -> tuple[float, float]:
    """(radius, width) of the droplet's edge: where the azimuthal average (quarter-pixel rings)
    falls half-way from its value just inside to the background, and the 25-75 % distance."""
    r, mean = _ring_means(pixels, x, y, 0.25)
    near = (r > 0.7 * r0) & (r < 1.3 * r0 + 4 * SMOOTH_PX)
    r, mean = r[near], mean[near] - background
    inside = mean[r < r0 - 2 * SMOOTH_PX]
    top = float(np.median(inside[-8:])) if len(inside) else float(mean[0])

    def crossing(level) -> float:
        above = mean >= level * top
        j = len(above) - 1 - int(np.argmax(above[::-1]))  # the last ring above the level
        if j + 1 >= len(r):
            return float(r[-1])
        a, b = mean[j], mean[j + 1]
        return float(r[j] + (r[j + 1] - r[j]) * (a - level * top) / (a - b)) if a != b else float(r[j])
    radius, width = crossing(0.5), max(crossing(0.25) - crossing(0.75), 0.05)
    return _blurred_ramp(r, mean, radius, width / STEP_WIDTH, top)


def _blurred_ramp(r, mean, radius, sigma, top) -> tuple[float, float]:
    """(radius, width) of the edge refined by least squares: within EDGE_WINDOW standard deviations
    (and 3 pixels at least) of the edge, the rings' means against a linear ramp a + b (r - R)
    inside, 0 outside, blurred by a Gaussian of s: (a + b x) Phi(-x / s) - b s phi(x / s), x = r - R
    (the droplet's curvature left out: s / R ~ 0.02). A density that falls or rises toward the edge
    moves the half-way point off the edge; the ramp does not. The width is 1.349 s."""
    from scipy.optimize import least_squares
    from scipy.stats import norm

    window = max(EDGE_WINDOW * sigma, 3.0)
    use = np.abs(r - radius) < window
    rr, mm = r[use], mean[use]

    def residual(p) -> np.ndarray:
        R, s, a, b = p
        x = rr - R
        return (a + b * x) * norm.cdf(-x / s) - b * s * norm.pdf(x / s) - mm
    found = least_squares(residual, [radius, sigma, top, 0.0], x_scale=[sigma, sigma, abs(top) or 1.0, 0.1],
                          bounds=([radius - window, 0.05, -np.inf, -np.inf], [radius + window, window, np.inf, np.inf]))
    if not found.success:
        return radius, sigma * STEP_WIDTH
    return float(found.x[0]), float(found.x[1]) * STEP_WIDTH


def image_profile(image, background=None, radius_um=None) -> tuple[Profile, Droplet, dict[str, np.ndarray]]:
    """(the Profile, the Droplet, the columns of profile.csv: r, intensity, weight, se, pixels)
    of ``image``; r in micrometres when the radius is known (``radius_um``, else the radius in
    pixels times the image's pixel size), else in droplet radii."""
    drop = find_droplet(image, background)
    pixels = image.pixels if drop.slice is None else image.pixels[drop.slice]
    yy, xx = np.indices(pixels.shape)
    inplane = np.sqrt(1.0 - drop.height ** 2)  # the section's radius in droplet radii
    rho = (np.hypot(xx - drop.x, yy - drop.y) / drop.radius_px).ravel()
    inner = 1.0 - EDGE_WIDTHS * drop.edge_width_px / drop.radius_px
    rings = max(int(round(drop.radius_px)), 4)
    k = np.floor(rho * rings).astype(int)
    use = rho <= inner
    k, values, rho = k[use], pixels.ravel()[use] - drop.background, rho[use]
    n = np.bincount(k, minlength=rings)
    s1, s2 = np.bincount(k, values, minlength=rings), np.bincount(k, values ** 2, minlength=rings)
    R = np.bincount(k, rho, minlength=rings) / np.maximum(n, 1)
    ok = n >= RING_PIXELS
    mean = s1[ok] / n[ok]
    var = np.maximum(s2[ok] / n[ok] - mean ** 2, 0.0) * n[ok] / np.maximum(n[ok] - 1, 1)
    whole = drop.radius_px / inplane  # the droplet's radius (pixels)
    if radius_um is None and image.pixel_um is not None:
        radius_um = whole * image.pixel_um
    profile = Profile(R=np.minimum(R[ok], 1.0) * inplane, intensity=mean, weight=n[ok].astype(float),
                      radius_um=radius_um, name=os.path.splitext(image.name)[0], offset=drop.background,
                      blur=drop.edge_width_px / STEP_WIDTH / whole, height=drop.height)
    r = profile.R * radius_um if radius_um else profile.R
    columns = {"r": r, "intensity": mean, "weight": profile.weight, "se": np.sqrt(var / n[ok]),
               "pixels": n[ok].astype(float), "offset": np.full(len(mean), drop.background),
               "blur": np.full(len(mean), profile.blur), "height": np.full(len(mean), profile.height)}
    return profile, drop, columns


@dataclass(frozen=True)
class ImageProfile:
    """An image's profile (what a fit uses), its droplet, profile.csv's columns and the image."""

    profile: Profile
    droplet: Droplet
    columns: dict
    image: Image

    def facts(self) -> dict:
        """fit.json's record of how the profile was made."""
        d = self.droplet
        return {"name": self.image.name, "centre_px": [d.x, d.y], "radius_px": d.radius_px,
                "radius_um": self.profile.radius_um, "pixel_um": self.image.pixel_um, "slice": d.slice,
                "height": d.height,
                "background": d.background, "edge_width_px": d.edge_width_px, "rings": len(self.profile.R),
                "inner_R_max": float(self.profile.R.max()), "words": d.words}


def profile_images(paths, radii=None, background=None) -> list[ImageProfile]:
    """The ImageProfiles of the image files ``paths`` (``radii`` in micrometres, one per image, override
    the files' pixel sizes). Several images are droplets sharing v0 / lambda (V0 scales as 1 / radius):
    each needs its radius in micrometres, from its pixel size or ``radii``; ValueError (one line) if not."""
    radii = list(radii) if radii else [None] * len(paths)
    if len(radii) != len(paths):
        raise ValueError(f"give one --radius per --image ({len(paths)} images, {len(radii)} radii)")
    made = []
    for path, radius in zip(paths, radii):
        image = read_image(path)
        if len(paths) > 1 and radius is None and image.pixel_um is None:
            raise ValueError(f"{image.name}: no pixel size in the file, and several droplets share v0 / lambda "
                             "through their radii in micrometres: give --radius for each image")
        profile, droplet, columns = image_profile(image, background, radius)
        made.append(ImageProfile(profile=profile, droplet=droplet, columns=columns, image=image))
    return made
