"""Collective evaluation of fields: gathering dofs, radial profiles, peaks.

Every function here is collective: call it on all ranks.
"""

import numpy as np
from mpi4py import MPI


def gather_dofs(u, root=0):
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


def radial_profile(functions, root=0):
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


def global_extremum(u, op="max"):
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


def value_at_dof_near(u, point, tol=1e-10):
    """Value of ``u`` at the dof located at ``point`` (e.g. the centre), from
    whichever rank owns it; NaN if no dof sits there."""
    V = u.function_space
    n = V.dofmap.index_map.size_local
    x = V.tabulate_dof_coordinates()[:n]
    hit = np.flatnonzero(np.linalg.norm(x - np.asarray(point, dtype=float), axis=1) < tol)
    local = float(u.x.array[hit[0]]) if hit.size else np.nan
    found = [v for v in V.mesh.comm.allgather(local) if not np.isnan(v)]
    return found[0] if found else np.nan


__all__ = ["gather_dofs", "radial_profile", "global_extremum", "value_at_dof_near", "MPI"]
