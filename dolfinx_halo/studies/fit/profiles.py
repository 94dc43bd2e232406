"""Measured radial profiles: an intensity I proportional to the density A, with an unknown scale,
at radii r of one droplet.

A profile file is CSV with a header naming the columns ``r`` and ``intensity`` (and, optionally,
``weight``, the relative weight of each point, 1 / variance up to a common factor, and
``offset``, the background subtracted from the intensity, one value in every row: Poisson noise
counts its photons, and ``blur``, the optics' point spread in droplet radii, one value: the
model is blurred alike before it is compared, and ``height``, the section's height from the
droplet's centre in droplet radii, one value). r is in droplet radii (R in [0, 1]), or in
micrometres when the droplet's radius is given.
"""

import csv
import math
import os
from dataclasses import dataclass

import numpy as np

#: how far outside [0, 1] a radius may lie and still count as on the interval (rounding of r / radius)
EDGE = 1e-9


@dataclass(frozen=True)
class Profile:
    """One droplet's data: R (droplet radii), intensity, weight, its radius in
    micrometres (None: not given), a name (its file), the background subtracted
    from the intensity (``offset``) and the optics' blur (``blur``: the point spread's
    standard deviation in droplet radii; 0: none, the data are the density's own values) and the
    height of the image's section from the droplet's centre (``height``, droplet radii: R is then
    the distance in the section's plane, and the model is taken at sqrt(R^2 + height^2))."""

    R: np.ndarray
    intensity: np.ndarray
    weight: np.ndarray
    radius_um: float | None = None
    name: str = "profile"
    offset: float = 0.0
    blur: float = 0.0
    height: float = 0.0

    def __post_init__(self):
        check(self)


def check(profile) -> None:
    """Raise ValueError (one line, naming the profile) for data a fit cannot use."""
    name, R, I, w = profile.name, profile.R, profile.intensity, profile.weight
    if not (len(R) == len(I) == len(w)):
        raise ValueError(f"{name}: r, intensity and weight have different lengths")
    for label, values in (("r", R), ("intensity", I), ("weight", w)):
        if not np.all(np.isfinite(values)):
            raise ValueError(f"{name}: {label} has a value that is not a number (row {_first_bad(values) + 2})")
    if profile.radius_um is not None and not (math.isfinite(profile.radius_um) and profile.radius_um > 0):
        raise ValueError(f"{name}: the droplet radius must be > 0 micrometres, got {profile.radius_um}")
    outside = (R < -EDGE) | (R > 1 + EDGE)
    if outside.any():
        unit = f" (r / {profile.radius_um:g} um)" if profile.radius_um else " (r in droplet radii; give the "
        unit += "" if profile.radius_um else "radius if r is in micrometres)"
        raise ValueError(f"{name}: r = {R[outside][0]:g} droplet radii is outside [0, 1]{unit}")
    if np.any(w < 0) or not np.any(w > 0):
        raise ValueError(f"{name}: weights must be >= 0 and not all 0")


def _first_bad(values):
    return int(np.flatnonzero(~np.isfinite(values))[0])


def read_velocity(path, radius_um=None) -> Profile:
    """A measured velocity profile (PIV, a kymograph): the CSV file ``path`` with columns r and v
    (and optionally weight), v the radial velocity in the model's units (V = v / (lambda r0),
    negative inward: V = -V0 at the edge), held as a Profile whose intensity is v. ValueError
    (one line) for a file whose sign says outward flow at the edge (the boundary assembles and
    its polymerisation pushes inward: the v nearest the edge must be < 0)."""
    profile = read_profile(path, radius_um, value="v")
    edge = int(np.argmax(profile.R))
    if profile.intensity[edge] >= 0:
        raise ValueError(f"{profile.name}: v = {profile.intensity[edge]:g} at the outermost r says outward flow at the "
                         "edge; the model's is inward (negative v: -V0 at the edge; flip the sign convention)")
    return profile


def csv_rows(path, what) -> tuple[str, list[list[str]]]:
    """(the file's name, its rows but comments and blank lines) of the CSV file ``path``;
    ValueError (one line: cannot read the ``what``) where it cannot be read."""
    try:
        with open(path, newline="") as f:
            return os.path.basename(str(path)), [row for row in csv.reader(f)
                                                 if row and not row[0].lstrip().startswith("#")]
    except OSError as err:
        raise ValueError(f"cannot read the {what} {path}: {err.strerror}") from None


def read_profile(path, radius_um=None, value="intensity") -> Profile:
    """The Profile in the CSV file ``path`` (see the module docstring); r in
    micrometres when ``radius_um`` is given; ``value`` the column read as the
    intensity. ValueError (one line) for a file that is missing, has no r or
    value column, or holds a value that is not a number."""
    name, rows = csv_rows(path, "profile")
    if not rows:
        raise ValueError(f"{name}: empty (a header 'r,intensity[,weight]' and rows of numbers expected)")
    header = [h.strip() for h in rows[0]]
    for column in ("r", value):
        if column not in header:
            raise ValueError(f"{name}: no '{column}' column (the header is {','.join(header)}; "
                             f"expected r,{value}[,weight])")
    columns = {}
    for column in ("r", value, "weight", "offset", "blur", "height"):
        if column in header:
            k = header.index(column)
            try:
                columns[column] = np.array([float(row[k]) for row in rows[1:]])
            except (ValueError, IndexError):
                bad = next(i for i, row in enumerate(rows[1:]) if not _is_number(row, k))
                raise ValueError(f"{name}: row {bad + 2} has no number in column '{column}'") from None
    r = columns["r"]
    R = r / radius_um if radius_um else r
    one = {}
    for column in ("offset", "blur", "height"):  # one value a profile, in every row
        values = columns.get(column, np.zeros(1))
        if len(values) and np.ptp(values) > 0:
            raise ValueError(f"{name}: the column '{column}' must hold one value in every row")
        one[column] = float(values[0]) if len(values) else 0.0
    return Profile(R=R, intensity=columns[value], weight=columns.get("weight", np.ones_like(r)),
                   radius_um=radius_um, name=name, **one)


def _is_number(row, k):
    try:
        float(row[k])
        return True
    except (ValueError, IndexError):
        return False


def write_profile(path, profile) -> None:
    """Write ``profile`` as a profile file (r in micrometres if it has a radius)."""
    r = profile.R * profile.radius_um if profile.radius_um else profile.R
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["r", "intensity", "weight"])
        for row in zip(r, profile.intensity, profile.weight):
            writer.writerow([f"{v:.17g}" for v in row])
