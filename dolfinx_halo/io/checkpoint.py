"""Checkpoints: the state (A, e, V, T, step, dT) in HDF5, independent of the
number of ranks that wrote it.

Each dof value is stored with the coordinates of its dof, gathered to rank 0
and sorted, so a checkpoint written on any number of ranks is read back on any
other: the mesh is rebuilt the same way (it is made once and partitioned by
dolfinx), and each rank looks its dofs up by coordinates.

A checkpoint is written to ``NAME.h5.tmp`` and renamed to ``NAME.h5`` only when
complete, so a half-written file is never taken for the newest checkpoint.

Layout (readable with h5py, or any HDF5 tool, without this package):

    attrs   t, step, dt, ranks, dolfinx_halo_version, dolfinx_version, units,
            case (JSON: geometry, cells, degree, vdegree, params)
    A/x, A/values, e/x, e/values, V/x, V/values
            dof coordinates (n, 3) and values (n, 1; V: n x components),
            sorted by coordinates; attrs element ('Lagrange'), degree
    mesh/geometry (vertices, 3), mesh/topology (cells, vertices per cell)
            the mesh, vertices numbered by sorted coordinates; attrs
            cell_type ('interval', 'triangle', 'tetrahedron'), radial (the
            interval is R in [0, 1] of a strip, disk or ball)
"""

import glob
import json
import os
from typing import Any

import h5py
import numpy as np
from mpi4py import MPI

from ..version import __version__
from ..compat import DOLFINX_VERSION, cell_geometry_dofs
from . import signals
from .series import OutputSchedule
from .xdmf import UNITS

FIELDS = ("A", "e", "V")
_SCALE = 1e9  # coordinates are matched on a 1e-9 grid


def _keys(x):
    """Rows of rounded coordinates as sortable structured keys."""
    k = np.ascontiguousarray(np.round(np.asarray(x, dtype=np.float64) * _SCALE).astype(np.int64))
    return k.view(np.dtype([("x", np.int64), ("y", np.int64), ("z", np.int64)])).ravel()


def _owned(u):
    V = u.function_space
    n = V.dofmap.index_map.size_local
    bs = V.dofmap.index_map_bs
    return V.tabulate_dof_coordinates()[:n], u.x.array[: n * bs].reshape(n, bs)


def _gathered_mesh(model):
    """(vertices, cells) of the whole mesh on rank 0 (None elsewhere): the
    owned cells' vertex coordinates gathered, vertices numbered by sorted
    coordinates."""
    mesh = model.mesh
    n = mesh.topology.index_map(mesh.topology.dim).size_local
    corners = mesh.geometry.x[cell_geometry_dofs(mesh)[:n]]  # (cells, nodes, 3)
    parts = model.comm.gather(corners, root=0)
    if model.comm.rank != 0:
        return None, None
    corners = np.concatenate(parts)
    flat = corners.reshape(-1, 3)
    keys = _keys(flat)
    unique, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
    return flat[first], inverse.reshape(corners.shape[:2]).astype(np.int64)


def write_checkpoint(model, folder, t, step, dt) -> str:
    """Write the model state at (t, step) as folder/ckpt_STEP.h5 (collective)."""
    comm = model.comm
    vertices, cells = _gathered_mesh(model)
    gathered = {}
    for name in FIELDS:
        x, values = _owned(getattr(model, name))
        xs, vs = comm.gather(x, root=0), comm.gather(values, root=0)
        if comm.rank == 0:
            x, values = np.concatenate(xs), np.concatenate(vs)
            order = np.argsort(_keys(x), kind="stable")
            gathered[name] = (x[order], values[order])
    path = None
    if comm.rank == 0:
        os.makedirs(folder, exist_ok=True)
        path = os.path.join(folder, f"ckpt_{step:08d}.h5")
        with h5py.File(path + ".tmp", "w") as h5:
            h5.attrs.update({"t": t, "step": step, "dt": dt, "ranks": comm.size, "case": json.dumps(identity(model)),
                             "dolfinx_halo_version": __version__, "dolfinx_version": DOLFINX_VERSION,
                             "units": UNITS})
            for name, (x, values) in gathered.items():
                h5[f"{name}/x"] = x
                h5[f"{name}/values"] = values
                h5[name].attrs.update({"element": "Lagrange",
                                       "degree": model.vdegree if name == "V" else model.degree})
            h5["mesh/geometry"] = vertices
            h5["mesh/topology"] = cells
            h5["mesh"].attrs.update({"cell_type": {1: "interval", 2: "triangle", 3: "tetrahedron"}[
                model.mesh.topology.dim], "radial": bool(model.geometry.radial)})
        os.replace(path + ".tmp", path)
    return comm.bcast(path, root=0)


def identity(model) -> dict[str, Any]:
    """What a checkpoint must share with the case that resumes it."""
    graded = {"levels": model.levels} if model.levels else {}  # a locally refined mesh is no case's own
    return {"geometry": model.geometry.name, "mesh": model.geometry.mesh_kind, "cells": model.cells,
            "degree": model.degree, "vdegree": model.vdegree, "params": model.params.as_dict(), **graded}


def latest_checkpoint(folder, warn=None) -> str | None:
    """Path of the newest complete and readable checkpoint in ``folder``, or
    None; an unreadable newer one is skipped, with ``warn(message)``."""
    for path in sorted(glob.glob(os.path.join(folder, "ckpt_*.h5")), reverse=True):
        try:
            with h5py.File(path, "r") as h5:
                float(h5.attrs["t"])
                for name in FIELDS:
                    h5[f"{name}/values"].shape  # noqa: B018 (opens the dataset)
            return path
        except (OSError, KeyError, ValueError) as err:
            if warn is not None:
                warn(f"checkpoint {os.path.basename(path)} is unreadable ({type(err).__name__}): using an older one")
    return None


def checkpoint_identity(path) -> dict[str, Any] | None:
    """The identity (see :func:`identity`) stored in a checkpoint, or None (older files)."""
    with h5py.File(path, "r") as h5:
        text = h5.attrs.get("case")
    return None if text is None else json.loads(text)


def read_fields(path, comm) -> dict[str, Any]:
    """{name: (coordinates, values)}, the attributes and 'mesh': (vertices,
    cells) of a checkpoint, on every rank."""
    data = None
    if comm.rank == 0:
        with h5py.File(path, "r") as h5:
            data = {"attrs": {k: h5.attrs[k].item() for k in ("t", "step", "dt")},
                    "mesh": (h5["mesh/geometry"][...], h5["mesh/topology"][...])}
            for name in FIELDS:
                data[name] = (h5[f"{name}/x"][...], h5[f"{name}/values"][...])
    return comm.bcast(data, root=0)


def lookup(x_stored, values, x_query, where="") -> np.ndarray:
    """Stored values at the points x_query, matched by coordinates (exactly, on
    the 1e-9 grid); raises if a point is not in the checkpoint."""
    keys_stored, keys_query = _keys(x_stored), _keys(x_query)
    if len(keys_query) == 0:
        return values[:0]
    idx = np.minimum(np.searchsorted(keys_stored, keys_query), len(keys_stored) - 1)
    if not np.all(keys_stored[idx] == keys_query):
        raise ValueError(f"checkpoint does not match this mesh {where}")
    return values[idx]


def read_checkpoint(model, path) -> tuple[float, int, float]:
    """Load A, e, V (and A_old = A, e_old = e) from ``path``; returns (t, step, dt)."""
    data = read_fields(path, model.comm)
    for name in FIELDS:
        u = getattr(model, name)
        V = u.function_space
        n_all = V.dofmap.index_map.size_local + V.dofmap.index_map.num_ghosts
        x_local = V.tabulate_dof_coordinates()[:n_all]
        x_stored, values = data[name]
        u.x.array[: n_all * V.dofmap.index_map_bs] = lookup(x_stored, values, x_local, f"({path}: {name})").reshape(-1)
    model.commit()
    attrs = data["attrs"]
    return attrs["t"], int(attrs["step"]), attrs["dt"]


class CheckpointWriter:
    """Observer: a checkpoint every ``interval`` time units and at the end,
    with the step size in use (a resumed run goes on with it); and, when a
    signal has arrived on any rank (:mod:`dolfinx_halo.io.signals`), one more
    after the step in progress, then :class:`~dolfinx_halo.io.signals.Stopped`."""

    def __init__(self, folder, interval=None, t0=0.0):
        self.folder = folder
        self.schedule = OutputSchedule(interval, t0)

    def start(self, model, state) -> None:
        signals.arm()

    def __call__(self, model, state):
        signum = model.comm.allreduce(signals.pending, op=MPI.MAX)
        if state.final or self.schedule.due(state.t) or signum:
            path = write_checkpoint(model, self.folder, state.t, state.step, state.dt)
        if state.final or signum:
            signals.disarm()
        if signum:
            raise signals.Stopped(signum, path)
