"""Collective evaluation of fields: gathering dofs, radial profiles, peaks.

Every function here is collective: call it on all ranks.
"""

from typing import Any, Callable

import numpy as np
from dolfinx import fem
from dolfinx import geometry as dgeometry
from mpi4py import MPI

from .compat import bounding_box_tree, cell_candidates, cell_dofs


def gather_dofs(u, root=0) -> tuple[Any, Any]:
    """Coordinates and values of the owned dofs of scalar Function ``u`` from
    all ranks, concatenated on ``root`` (None elsewhere)."""
    V = u.function_space
    n = V.dofmap.index_map.size_local
    x = V.tabulate_dof_coordinates()[:n]
    values = u.x.array[:n].copy()
    comm = V.mesh.comm
    xs, vs = comm.gather(x, root=root), comm.gather(values, root=root)
    if comm.rank != root:
        return None, None
    return np.concatenate(xs), np.concatenate(vs)


def radial_profile(functions, root=0) -> dict[str, np.ndarray] | None:
    """Sorted profile {'r': ..., name: ...} of scalar Functions that share one
    space on the interval mesh [0, 1]; on ``root``, None elsewhere."""
    gathered = {name: gather_dofs(u, root) for name, u in functions.items()}
    if functions and next(iter(gathered.values()))[0] is None:
        return None
    columns = {}
    for name, (x, values) in gathered.items():
        if "r" not in columns:
            order = np.argsort(x[:, 0], kind="stable")
            columns["r"] = x[order, 0]
        columns[name] = values[order]
    return columns


def global_extremum(u, op="max") -> tuple[float, list[float]]:
    """(value, point) of the largest (or smallest) dof value of scalar ``u``."""
    V = u.function_space
    n = V.dofmap.index_map.size_local
    values = u.x.array[:n]
    comm = V.mesh.comm
    if n:
        i = int(np.argmax(values) if op == "max" else np.argmin(values))
        local = (float(values[i]), V.tabulate_dof_coordinates()[i].tolist())
    else:
        local = (-np.inf if op == "max" else np.inf, [np.nan] * 3)
    everything = comm.allgather(local)
    pick = max if op == "max" else min
    return pick(everything, key=lambda item: item[0])


def gather_triangles(u, root=0) -> tuple[Any, Any]:
    """For a scalar P1 Function on a triangle mesh: (coords (n, 3, 2), values (n, 3))
    of every owned cell, on ``root`` (None elsewhere), for matplotlib."""
    V = u.function_space
    mesh = V.mesh
    n = mesh.topology.index_map(mesh.topology.dim).size_local
    dofs = cell_dofs(V)[:n]
    x = V.tabulate_dof_coordinates()[dofs][:, :, :2]
    values = u.x.array[dofs]
    xs, vs = mesh.comm.gather(x, root=root), mesh.comm.gather(values, root=root)
    if mesh.comm.rank != root:
        return None, None
    return np.concatenate(xs), np.concatenate(vs)


def triangle_interpolator(vertices, triangles, values) -> Callable[[np.ndarray], np.ndarray]:
    """The P1 field of ``values`` at ``vertices`` (n, 2+) on ``triangles`` (m, 3), as a
    function of points (k, 2+) -> values; any conforming triangulation (matplotlib's
    trapezoid-map search). A point just outside (rounding on the boundary) takes the
    value of the nearest vertex. Serial: call it with the whole mesh."""
    from matplotlib.tri import LinearTriInterpolator, Triangulation

    f = LinearTriInterpolator(Triangulation(vertices[:, 0], vertices[:, 1], triangles), values)

    def at(points) -> np.ndarray:
        got = np.ma.filled(f(points[:, 0], points[:, 1]).astype(float), np.nan)
        lost = np.flatnonzero(~np.isfinite(got))
        for i in lost:
            got[i] = values[np.argmin(np.linalg.norm(vertices[:, :2] - points[i, :2], axis=1))]
        return got

    return at


def gathered_p1(u) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(vertices, triangles, values) of the whole P1 Function ``u`` on a triangle mesh,
    on every rank (vertices merged by coordinates)."""
    coords, values = gather_triangles(u, root=0)
    comm = u.function_space.mesh.comm
    if comm.rank == 0:
        flat, vals = coords.reshape(-1, 2), values.reshape(-1)
        keys = np.round(flat * 1e9).astype(np.int64)
        _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
        data = (flat[first], inverse.reshape(-1, 3), vals[first])
    return comm.bcast(data if comm.rank == 0 else None, root=0)


def transfer_p1(source, target) -> None:
    """target <- the P1 Function ``source`` (another mesh of the same domain) at target's
    dofs (collective): each point evaluated by a rank that owns a source cell holding it
    (exact for nested meshes; any partition of either mesh); a point outside the source
    mesh (a curved boundary's facets differ between meshes) takes its value at the point
    moved a tenth of the way toward the nearest source dof (further if still outside, else
    the nearest dof's value). (It interpolated in matplotlib's triangulation of the gathered cells, which
    found a centre-graded merge mesh shared by two ranks 'invalid'.)"""
    comm = target.function_space.mesh.comm
    mine = target.function_space.tabulate_dof_coordinates()
    points = np.concatenate(comm.allgather(mine))
    values = evaluate({"u": source}, points)["u"][:, 0]
    outside = np.flatnonzero(~np.isfinite(values))  # the same on every rank
    if outside.size:
        x, v = gather_dofs(source, root=0)
        x, v = comm.bcast(x, root=0), comm.bcast(v, root=0)
        near = np.array([int(np.argmin(np.linalg.norm(x - points[i], axis=1))) for i in outside])
        for step in (0.1, 0.3):  # moved toward the nearest source dof until inside
            moved = evaluate({"u": source}, points[outside] + step * (x[near] - points[outside]))["u"][:, 0]
            found = np.isfinite(moved)
            values[outside[found]] = moved[found]
            outside, near = outside[~found], near[~found]
        # the cell search misses some points on a refined mesh's straight boundary: the nearest dof
        values[outside] = v[near]
    first = sum(comm.allgather(len(mine))[: comm.rank])
    target.x.array[:] = values[first:first + len(mine)]
    target.x.scatter_forward()


class PointEvaluator:
    """Collective evaluation at fixed ``points`` ((n, 3) array, the same on every
    rank) of Functions on ``mesh``. The cell search is done once, here, so a
    monitor that samples every step pays only for the evaluation. Each point is
    evaluated by the lowest rank owning a cell that contains it."""

    def __init__(self, mesh, points):
        self.points = np.ascontiguousarray(points, dtype=np.float64)
        self.comm = comm = mesh.comm
        tdim = mesh.topology.dim
        num_owned = mesh.topology.index_map(tdim).size_local
        tree = bounding_box_tree(mesh, tdim)
        colliding = dgeometry.compute_colliding_cells(mesh, cell_candidates(tree, self.points), self.points)
        cells = np.full(len(self.points), -1, dtype=np.int32)
        for i in range(len(self.points)):
            links = colliding.links(i)
            links = links[links < num_owned]
            if links.size:
                cells[i] = links[0]
        candidate = np.where(cells >= 0, comm.rank, comm.size).astype(np.int32)
        self.owner = np.empty_like(candidate)
        comm.Allreduce(candidate, self.owner, op=MPI.MIN)
        self.mine = np.flatnonzero((self.owner == comm.rank) & (cells >= 0))
        self.cells = cells[self.mine]

    def __call__(self, functions):
        """{name: (n, value_size) array} on every rank; NaN outside the mesh."""
        out = {}
        for name, u in functions.items():
            size = int(np.prod(u.ufl_shape)) if u.ufl_shape else 1
            values = np.zeros((len(self.points), size))
            if self.mine.size:
                values[self.mine] = u.eval(self.points[self.mine], self.cells).reshape(len(self.mine), size)
            self.comm.Allreduce(MPI.IN_PLACE, values, op=MPI.SUM)
            values[self.owner == self.comm.size] = np.nan
            out[name] = values
        return out


def evaluate(functions, points) -> dict[str, np.ndarray]:
    """One-off collective evaluation of Functions (on one mesh) at ``points``."""
    mesh = next(iter(functions.values())).function_space.mesh
    return PointEvaluator(mesh, points)(functions)


def local_maximum(u, point, nodes=13) -> tuple[float, np.ndarray] | None:
    """(value, where) of the maximum of the quadratic least-squares fit of scalar ``u`` at
    its ``nodes`` dofs nearest ``point`` (its largest dof; every rank), or None where the
    fit has no maximum within the distance from ``point`` to its nearest other dof
    (a maximum on the boundary, or too flat to place)."""
    V = u.function_space
    n = V.dofmap.index_map.size_local
    x, values = V.tabulate_dof_coordinates()[:n], u.x.array[:n]
    comm = V.mesh.comm
    order = np.argsort(np.linalg.norm(x - point, axis=1))[:nodes]
    xs = np.concatenate(comm.allgather(x[order]))
    vs = np.concatenate(comm.allgather(values[order]))
    near = np.argsort(np.linalg.norm(xs - point, axis=1))[:nodes]
    dim = V.mesh.topology.dim
    d, v = (xs[near] - point)[:, :dim], vs[near]
    spacing = np.sort(np.linalg.norm(d, axis=1))[1]
    pairs = [(i, j) for i in range(dim) for j in range(i, dim)]
    basis = np.column_stack([np.ones(len(d)), d, *[d[:, i] * d[:, j] for i, j in pairs]])
    if len(d) < basis.shape[1] + 3:
        return None
    c = np.linalg.lstsq(basis, v, rcond=None)[0]
    g, H = c[1:dim + 1], np.zeros((dim, dim))
    for (i, j), cij in zip(pairs, c[dim + 1:]):
        H[i, j] += cij if i != j else 2 * cij
        H[j, i] = H[i, j]
    if np.any(np.linalg.eigvalsh(H) >= 0):
        return None
    s = -np.linalg.solve(H, g)
    if np.linalg.norm(s) > spacing:
        return None
    where = np.array(point, dtype=float)
    where[:dim] += s
    return float(c[0] + g @ s + 0.5 * s @ H @ s), where


def sphere_directions(dim, n) -> np.ndarray:
    """``n`` unit vectors (n, 3) spread evenly over the circle (dim 2, in the x-y plane) or the
    sphere (dim 3, a Fibonacci lattice)."""
    k = np.arange(n) + 0.5
    if dim == 2:
        t = 2 * np.pi * k / n
        return np.stack([np.cos(t), np.sin(t), np.zeros(n)], axis=1)
    polar, azimuth = np.arccos(1 - 2 * k / n), np.pi * (1 + 5 ** 0.5) * k
    return np.stack([np.cos(azimuth) * np.sin(polar), np.sin(azimuth) * np.sin(polar), np.cos(polar)], axis=1)


def shell_means(u, centre, radii, directions, weights=None) -> np.ndarray:
    """The mean of scalar ``u`` over each circle (sphere) of radius ``radii`` about ``centre``,
    sampled along ``directions`` with ``weights`` (default equal; every rank; points outside
    the mesh left out)."""
    points = centre[None, None, :] + radii[:, None, None] * directions[None, :, :]
    values = evaluate({"u": u}, points.reshape(-1, 3))["u"][:, 0].reshape(len(radii), len(directions))
    w = np.broadcast_to(np.ones(len(directions)) if weights is None else np.asarray(weights), values.shape)
    inside = np.isfinite(values)
    total = np.where(inside, w, 0.0).sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):  # a shell with no point inside: NaN
        return np.where(inside, values * w, 0.0).sum(axis=1) / np.where(total > 0, total, np.nan)


def smoothed_maximum(r, m, window) -> tuple[float, float]:
    """(max, where) of the sampled profile m(r): the largest sample, refined by the maximum of
    the quartic least-squares fit of the samples within ``window`` of it (a maximum at either
    end of r, or a fit whose maximum leaves the window, keeps the sample)."""
    i = int(np.argmax(m))
    near = np.abs(r - r[i]) <= window
    if i in (0, len(r) - 1) or near.sum() < 7:
        return float(m[i]), float(r[i])
    fit = np.polynomial.Polynomial.fit(r[near], m[near], 4)
    fine = np.linspace(r[near][0], r[near][-1], 2001)
    j = int(np.argmax(fit(fine)))
    if j in (0, len(fine) - 1):
        return float(m[i]), float(r[i])
    return float(fit(fine[j])), float(fine[j])


__all__ = ["gather_dofs", "gather_triangles", "gathered_p1", "radial_profile", "global_extremum", "evaluate",
           "transfer_p1", "triangle_interpolator", "PointEvaluator", "local_maximum", "sphere_directions", "shell_means",
           "smoothed_maximum"]


def relative_l2_error(model, exact_A) -> float:
    """|A - exact| / |exact| in the volume-weighted L2 norm (``exact_A`` a UFL expression)."""
    ops = model.ops
    num = fem.assemble_scalar(fem.form((model.A - exact_A) ** 2 * ops.J * ops.dx))
    den = fem.assemble_scalar(fem.form(exact_A ** 2 * ops.J * ops.dx))
    num, den = (model.comm.allreduce(v, op=MPI.SUM) for v in (num, den))
    return float(np.sqrt(num / den))
