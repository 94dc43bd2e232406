"""The stress suite's independent judge: it reads only what a run wrote
(summary.json, case.json and the fields as the run's geometry reads them back)
and recomputes positivity, the alpha = 0 profile, the exact balances of a
steady state and, for a completed fixed-step run, the peak of A against the
same case under BDF2's error control (another scheme, its step chosen by
JUDGE_RTOL). Its tolerances are JUDGE_MARGIN times the checks' own."""

import json
import math
import os
from dataclasses import replace

import numpy as np
from mpi4py import MPI

from ..case import Case
from ..driver.checks import BALANCE, POSITIVITY, POSITIVITY_CORE_CELLS
from ..driver.policy import policy_for
from ..geometry import get_geometry
from ..simulation import run

JUDGE_MARGIN = 2.0
#: alpha = 0 steady profiles: the accuracy the default (graded) radial mesh gives for r >= EXACT_FROM
EXACT_ACCURACY, EXACT_FROM = 1e-3, 1e-3
#: a completed fixed-step run agrees with the error-controlled BDF2 run at JUDGE_RTOL to this (peak of A)
TIME_ACCURACY, JUDGE_RTOL = 0.05, 1e-4


def judge_folder(folder, rerun=True) -> tuple[str, str]:
    """(verdict, reason) of the judge for one run folder: 'ok', or 'bad' with the
    reason, recomputed from summary.json and the fields the run wrote (its
    geometry reads them: Geometry.read_fields)."""
    with open(os.path.join(folder, "summary.json")) as f:
        s = json.load(f)
    if s["status"] not in ("steady", "completed"):
        return "n/a", s["status"]
    p = s["params"]
    extent = (s.get("case") or {}).get("extent")
    geometry = get_geometry(s["geometry"])
    geometry = (geometry.with_extent(extent) if extent else geometry).meshed(s.get("mesh") or "uniform")
    fields = geometry.read_fields(folder)
    x, cells, A, e = fields["x"], fields["cells"], fields["A"], fields["e"]
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(e))):
        return "bad", "non-finite values"
    r = geometry.distance_from_centre(x)
    outside = r >= geometry.core_radius(s["cells"], POSITIVITY_CORE_CELLS - 0.5) - 1e-12  # the checks' core
    lo, hi = A[outside].min(), A[outside].max()
    if lo < -JUDGE_MARGIN * POSITIVITY * hi:
        return "bad", f"positivity: min A {lo:.3g}, max A {hi:.3g}"
    exact = geometry.exact_density(p, r) if s["status"] == "steady" else None
    if exact is not None:  # alpha = 0: the profile against the closed form, where it is resolved
        far = r >= EXACT_FROM
        worst = float(np.max(np.abs(A[far] / exact[far] - 1)))
        if worst > JUDGE_MARGIN * EXACT_ACCURACY:
            return "bad", f"alpha = 0: A off the exact solution by {worst:.2g} (relative) at r >= {EXACT_FROM:g}"
    if s["status"] == "steady":
        tol = JUDGE_MARGIN * BALANCE
        mean_A = domain_mean(geometry, x, cells, A)
        mean_relax = domain_mean(geometry, x, cells, e, lambda u: _relaxation(u, p["relaxation"]))
        influx = geometry.mean_influx(p["V0"])  # per volume, of a unit boundary density
        supply_A, influx_e = p["B"] + influx, influx * p["e_b"]
        out_A, out_e = geometry.outflux_per_volume(fields, A), geometry.outflux_per_volume(fields, e)
        dA = abs(p["Gamma"] * mean_A + out_A - supply_A) / supply_A
        if dA > tol:
            return "bad", f"balance of A: Gamma mean A = {p['Gamma'] * mean_A:.4g} against {supply_A:.4g}"
        de = abs(mean_relax + influx_e - out_e) / max(influx_e, abs(mean_relax))
        if de > tol:
            return "bad", f"balance of e: mean k(e)(1 - e) = {mean_relax:.4g} against {-influx_e:.4g}"
    elif rerun and policy_for(geometry).reruns_for_time_accuracy:
        return _time_accuracy(folder, s)
    return "ok", ""


def _relaxation(e, law):
    """k(e)(1 - e) of the strain law: linear 1 - e, quadratic (1 - e)|1 - e|."""
    return (1 - e) if law == "linear" else (1 - e) * np.abs(1 - e)


def domain_mean(geometry, x, cells, u, law=None) -> float:
    """Mean over the domain of law(u) for the P1 field u at the nodes x of
    ``cells``, with the geometry's volume weight: on intervals 3-point
    Gauss-Legendre in each cell (exact for u R^(d-1), d <= 3; the trapezoidal
    rule was off by 15 % next to a singular centre), on triangles the centroids
    of TRIANGLE_SPLIT^2 equal subtriangles (exact for P1 u; a nonlinear law of
    it converges: the vertex rule gave -15.08 for the quadratic law's mean where
    this gives -11.73, the P1 field of stress case c0099 through a layer), on
    tetrahedra the vertex rule (exact for P1)."""
    law = law or (lambda v: v)
    if cells.shape[1] == 2:
        g, wg = np.polynomial.legendre.leggauss(3)
        a, b = x[cells[:, 0], :1], x[cells[:, 1], :1]
        t = 0.5 * (1 + g[None, :])
        points = a + (b - a) * t
        values = u[cells[:, 0], None] * (1 - t) + u[cells[:, 1], None] * t
        w = 0.5 * np.abs(b - a) * wg[None, :]
        weight = geometry.volume_weight(np.column_stack([points.ravel(), np.zeros((points.size, 2))]))
        w = w * weight.reshape(points.shape)
        return float(np.sum(w * law(values)) / np.sum(w))
    corners = x[cells][:, :, : cells.shape[1] - 1]
    edges = corners[:, 1:] - corners[:, :1]
    volumes = np.abs(np.linalg.det(edges)) / math.factorial(cells.shape[1] - 1)
    values = u[cells] @ _subtriangle_centroids(TRIANGLE_SPLIT).T if cells.shape[1] == 3 else u[cells]
    return float(np.sum(volumes * law(values).mean(axis=1)) / np.sum(volumes))


#: subtriangles per edge of the judge's rule on triangles
TRIANGLE_SPLIT = 8


def _subtriangle_centroids(n):
    """Barycentric coordinates (n^2, 3) of the centroids of the n^2 equal subtriangles."""
    b = [((i + 1 / 3) / n, (j + 1 / 3) / n) for i in range(n) for j in range(n - i)]
    b += [((i + 2 / 3) / n, (j + 2 / 3) / n) for i in range(n) for j in range(n - i - 1)]
    b = np.array(b)
    return np.column_stack([1 - b.sum(axis=1), b])


def _time_accuracy(folder, s):
    """Run a completed fixed-step case again with BDF2 under error control
    (rtol JUDGE_RTOL); compare the peak of A at T. A fixed step of dT / 4 was
    no reference: its step guard stops where the run's first steps, exempt
    from it, stepped over the transient (stress paper-box case 16)."""
    with open(os.path.join(folder, "case.json")) as f:
        case = Case.from_dict(json.load(f))
    finer = replace(case, dt=None, cfl=None, rtol=JUDGE_RTOL, output_interval=case.T)
    again = run(finer, os.path.join(folder, "judge_bdf2"), comm=MPI.COMM_SELF, log=lambda *a, **k: None).summary
    if again["status"] != "completed":
        return "bad", f"BDF2 at rtol {JUDGE_RTOL:g} gives status {again['status']}"
    rel = abs(again["peak_A"] - s["peak_A"]) / max(abs(again["peak_A"]), 1e-300)
    if rel > TIME_ACCURACY:
        return "bad", f"time step: peak A {s['peak_A']:.4g}, with BDF2 at rtol {JUDGE_RTOL:g} {again['peak_A']:.4g}"
    return "ok", ""
