"""The steady cases of the bench: the alpha = 0 closed form (strip, cylinder,
sphere, disk, ball) and the sphere halo against a self-converged reference."""

import time
from typing import Any

import numpy as np
from mpi4py import MPI

from ... import exact
from ...case import Case
from ...driver.policy import policy_for
from ...evaluation import radial_profile, relative_l2_error
from ...geometry import RADIAL, get_geometry
from ...parameters import Parameters
from ...simulation import run
from ...solvers import options_given

#: the closed-form case: a smooth A = c + (1 - c) R^(Gamma/V0 - d) with B > 0
PARAMS = Parameters(alpha=0.0, M=0.0, Gamma=1.5, V0=0.2, B=0.5)


#: (label, the steady solver, degree of A and e); pseudo-time at its geometry's Courant number, to T_max 300
METHODS = (("newton P1", "newton", 1), ("newton P2", "newton", 2), ("pseudo-time P1", "pseudo-time", 1))
CELLS, QUICK_CELLS = (20, 40, 80, 160, 320, 640), (20, 40, 80)
#: the closed form: (geometry, methods, cells, quick cells, pseudo-time tol); on the gmsh meshes
#: cells = 1/h, the ball by the pseudo-time loop (its default: a factorisation of the 3D
#: coupled Jacobian is costly)
SERIES = tuple((g, METHODS, CELLS, QUICK_CELLS, 1e-10) for g in RADIAL) + (
    ("disk", METHODS[:1], (8, 16, 32), (8, 16), 1e-8),
    ("ball", METHODS[2:], (8, 12), (), 1e-8))
#: the halo case, its methods (label, degree, factorisation) and its reference
HALO = Parameters(alpha=0.1, Gamma=2.5, V0=1.0, M=0.0, B=0.0, nu=1.0)
HALO_METHODS = (("newton P1", 1, None), ("newton P2", 2, None), ("newton P1 mumps", 1, "mumps"))
REFERENCE_CELLS, QUICK_REFERENCE_CELLS = 2560, 640


def _case(geometry, params, cells, degree, solver, **options):
    """The bench's Case of one method: its geometry's own (uniform) mesh, no refinement,
    probe or eigenvalues (the method alone is timed; solve_s is its solve)."""
    return Case(geometry=geometry, mesh=get_geometry(geometry).mesh_kind, params=params, cells=cells, degree=degree,
                steady=True, solver=solver, stability=False, refine="off", diagnose=False, **options)


def _quiet(*args, **kwargs):
    pass


def measure(geometry, method, cells, tol=1e-10, comm=MPI.COMM_SELF) -> dict[str, Any]:
    """One row: the closed-form case solved by ``method`` on ``cells`` cells
    (a pseudo-time search to mean rates ``tol``)."""
    label, solver, degree = method
    start = time.perf_counter()
    result = run(_case(geometry, PARAMS, cells, degree, solver, tol=tol, T_max=300.0,
                       cfl=policy_for(get_geometry(geometry)).pseudo_time_cfl), comm=comm, log=_quiet)
    wall = time.perf_counter() - start
    model: Any = result.model
    r = model.geometry.distance_expression(model.ops)
    error = relative_l2_error(model, exact.density_alpha0(r, PARAMS.Gamma, PARAMS.V0, PARAMS.B, model.geometry.dim))
    return {"case": f"alpha0 {geometry}", "method": label, "cells": cells, "wall_s": wall,
            "solve_s": result.wall_s, "error": error, "status": result.status,
            "failed_checks": result.failed_checks}


def radial_state(geometry, params, cells, degree, factorisation=None,
                 comm=MPI.COMM_SELF) -> tuple[dict[str, Any], np.ndarray, np.ndarray]:
    """(row facts, sorted dof coordinates, A there) of a Newton steady state;
    ``factorisation`` overrides the direct solver package of every solve."""
    given = {f"{prefix}pc_factor_mat_solver_type": factorisation for prefix in ("halo_snes_", "halo_V_")} \
        if factorisation else {}
    with options_given(given):  # as a user gives them after '--'
        start = time.perf_counter()
        result = run(_case(geometry, params, cells, degree, "newton"), comm=comm, log=_quiet)
        wall = time.perf_counter() - start
    model: Any = result.model
    profile: Any  # (never None on one process)
    profile = radial_profile({"A": model.A})  # sorted by R (one process)
    facts = {"cells": cells, "wall_s": wall, "solve_s": result.wall_s, "status": result.status,
             "failed_checks": result.failed_checks}
    return facts, profile["r"], profile["A"]


def nested_l2_error(coarse, degree, fine, fine_degree, d) -> float:
    """Relative, volume-weighted L2 distance of two Lagrange fields on nested
    uniform interval meshes of [0, 1] (each (sorted nodes, values)), exact up
    to rounding: Gauss points of the fine cells, weight R^(d-1)."""
    xf, vf = fine
    n = (len(xf) - 1) // fine_degree
    g, w = np.polynomial.legendre.leggauss(fine_degree + 3)
    xq = ((np.arange(n)[:, None] + (g[None, :] + 1.0) / 2.0) / n).ravel()
    wq = np.tile(w / 2.0, n) / n * xq ** (d - 1)
    ref = _lagrange(xf, vf, fine_degree, xq)
    return float(np.sqrt(np.sum(wq * (_lagrange(*coarse, degree, xq) - ref) ** 2)  # type: ignore[call-arg]
                         / np.sum(wq * ref ** 2)))


def _lagrange(nodes, values, k, x):
    """The degree-k Lagrange field of (sorted) nodes on a uniform mesh, at x."""
    n = (len(nodes) - 1) // k
    cell = np.minimum((x * n).astype(int), n - 1)
    out = np.zeros_like(x)
    for j in range(k + 1):
        lj = np.ones_like(x)
        for m in range(k + 1):
            if m != j:
                lj *= (x - nodes[k * cell + m]) / (nodes[k * cell + j] - nodes[k * cell + m])
        out += lj * values[k * cell + j]
    return out


def halo_rows(quick, log) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """The halo case: every method and resolution against the reference, and the
    reference's own error (Richardson from half its cells, P2: order 3)."""
    cells_ref = QUICK_REFERENCE_CELLS if quick else REFERENCE_CELLS
    (facts, *fine), (half_facts, *half) = (radial_state("sphere", HALO, n, 2) for n in (cells_ref, cells_ref // 2))
    for f in (facts, half_facts):  # a reference is a certified state, or there is no bench of this case
        if f["status"] != "steady":
            raise RuntimeError(f"bench: the halo reference at {f['cells']} cells is {f['status']} "
                               f"({', '.join(f['failed_checks'])}): no reference to measure against")
    ref_error = nested_l2_error(half, 2, fine, 2, 3) / (2 ** 3 - 1)
    rows = []
    for label, degree, factorisation in HALO_METHODS:
        previous: float | None = None
        for cells in QUICK_CELLS if quick else CELLS:
            facts, *state = radial_state("sphere", HALO, cells, degree, factorisation)
            error = float(nested_l2_error(state, degree, fine, 2, 3))
            row = {"case": "halo sphere", "method": label, **facts, "error": error}
            backed = row["status"] == "steady"
            row["order"] = np.log2(previous / error) if previous and backed else np.nan
            previous = error if backed else None
            rows.append(row)
            log(f"bench: halo sphere      {label:15s} {cells:5d} cells  error {row['error']:.3g}  "
                f"solve {row['solve_s']:.4f} s  ({row['status']})")
    return rows, {"cells": cells_ref, "degree": 2, "error_estimate": ref_error}


def steady_rows(quick, log) -> list[dict[str, Any]]:
    """Every closed-form series (each resolution against the exact A; the
    observed order between successive certified resolutions)."""
    rows = []
    for geometry, methods, many, few, tol in SERIES:
        for method in methods:
            previous: tuple[float, int] | None = None
            for cells in few if quick else many:
                row = measure(geometry, method, cells, tol)
                backed = row["status"] == "steady"  # every check passed
                row["order"] = (np.log(previous[0] / row["error"]) / np.log(cells / previous[1])
                                if previous and backed else np.nan)
                previous = (row["error"], cells) if backed else None
                rows.append(row)
                log(f"bench: {row['case']:16s} {row['method']:15s} {cells:5d} cells  "
                    + (f"error {row['error']:.3g}  solve {row['solve_s']:.4f} s  whole {row['wall_s']:.3f} s"
                       if backed else f"{row['status']} ({', '.join(row['failed_checks'])}): not counted"))
    return rows
