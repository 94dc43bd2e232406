"""A measured FRAP recovery curve, and the model's at a fitted state.

A recovery file is CSV with a header naming the columns ``t`` (time since the bleach, in the
model's unit 1 / lambda) and ``F`` (the region's fluorescence normalised to 0 just after the
bleach and 1 before it), optionally ``weight`` (1 / variance up to a common factor). The bleached
region is given beside it (R1, R2 in droplet radii; R1 = 0 a central spot). The model's recovery
is :func:`dolfinx_halo.studies.frap.recovery` of the droplet's steady state; its derivatives come
from the state's sensitivities (dA, dV), which F depends on smoothly, by central differences.
"""

from dataclasses import dataclass

import numpy as np

from .. import frap
from .profiles import csv_rows


@dataclass(frozen=True)
class Recovery:
    """One droplet's FRAP data: times, the normalised recovery F, weights, the bleached region."""

    t: np.ndarray
    F: np.ndarray
    weight: np.ndarray
    region: tuple[float, float]
    name: str = "recovery"

    def __post_init__(self):
        R1, R2 = self.region
        if not 0.0 <= R1 < R2 <= 1.0:
            raise ValueError(f"{self.name}: the bleached region must be 0 <= R1 < R2 <= 1 droplet radii, "
                             f"got {R1:g}, {R2:g}")
        if not (len(self.t) == len(self.F) == len(self.weight)) or len(self.t) < 2:
            raise ValueError(f"{self.name}: t, F and weight need the same length, at least 2 rows")
        for label, v in (("t", self.t), ("F", self.F), ("weight", self.weight)):
            if not np.all(np.isfinite(v)):
                raise ValueError(f"{self.name}: {label} has a value that is not a number")
        if np.any(self.t < 0) or np.any(np.diff(self.t) <= 0):
            raise ValueError(f"{self.name}: the times must be >= 0 and increasing")
        if np.any(self.weight < 0) or not np.any(self.weight > 0):
            raise ValueError(f"{self.name}: weights must be >= 0 and not all 0")


def read_recovery(path, region) -> Recovery:
    """The Recovery in the CSV file ``path`` (the module docstring) of the bleached ``region``;
    ValueError (one line) for a file that is missing or malformed."""
    name, rows = csv_rows(path, "recovery")
    header = [h.strip() for h in rows[0]] if rows else []
    if "t" not in header or "F" not in header:
        raise ValueError(f"{name}: a header with columns t,F[,weight] expected (got {','.join(header) or 'nothing'})")
    columns = {}
    for column in ("t", "F", "weight"):
        if column in header:
            k = header.index(column)
            try:
                columns[column] = np.array([float(row[k]) for row in rows[1:]])
            except (ValueError, IndexError):
                raise ValueError(f"{name}: column {column} holds a value that is not a number") from None
    w = columns.get("weight", np.ones(len(columns["t"])))
    return Recovery(columns["t"], columns["F"], w, (float(region[0]), float(region[1])), name)


def model_recovery(density, flow, dA, names, params, d: int,
                   data: Recovery) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """(F at the data's times, {name: dF/dname}) of a steady state, ``density`` (A's node radii, A)
    and ``flow`` (V's node radii, V), whose sensitivities are ``dA``
    (:func:`dolfinx_halo.model.sensitivity.sensitivities`)."""
    (R, A), (R_V, V) = density, flow
    F = frap.recovery(R, A, R_V, V, d, params.Gamma, data.region, data.t)
    dF = {n: frap.recovery_derivative(R, A, dA[n]["A"], R_V, V, dA[n]["V"], d, params.Gamma,
                                      1.0 if n == "Gamma" else 0.0, data.region, data.t) for n in names}
    return F, dF
