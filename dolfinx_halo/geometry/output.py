"""What a geometry's state looks like from outside: whether scenes draw it, how a
profile along a radius and the peak are sampled, how a run's last frame is read
back (the independent judge), what leaves through the boundary. The base
behaviour of a 2D/3D mesh; the radial reductions and round droplets override it."""

import os
from typing import Any, Callable

import numpy as np

from ..evaluation import evaluate, global_extremum, local_maximum
from ..io.xdmf import read_frame


class Output:
    """The sampling half of :class:`.base.Geometry`."""

    @property
    def draws_frames(self) -> bool:
        """Whether scenes draw PNG frames of A (2D meshes)."""
        return self.mesh_dim == 2  # type: ignore[attr-defined]  # Output is a mixin of Geometry

    #: whether scenes draw profile.png (A, e, V against R)
    draws_profile = False

    #: the name of the coordinate a ParaView index adds as a field (radial: 'R'), or None
    coordinate_field: str | None = None

    def unfold(self, coords) -> list[np.ndarray]:
        """Copies of the (n, 3, 2) triangle coordinates of a picture that tile the
        whole droplet from the part computed (the part itself, here)."""
        return [coords]

    def profile(self, functions, samples=201) -> dict[str, np.ndarray] | None:
        """{'r': ..., name: ...} along the ray from the centre along +x, sorted by
        r, at ``samples`` points, the x component of vectors (the radial one on
        that ray); rank 0, None elsewhere (collective)."""
        r = np.linspace(0.0, self.radius(), samples)  # type: ignore[attr-defined]
        points = self.centre_point[None, :] + r[:, None] * np.array([1.0, 0.0, 0.0])  # type: ignore[attr-defined]
        points[-1, 0] -= 1e-12  # on the boundary, not just outside it
        values = evaluate(functions, points)
        comm = next(iter(functions.values())).function_space.mesh.comm
        return {"r": r, **{name: v[:, 0] for name, v in values.items()}} if comm.rank == 0 else None

    def peak(self, A) -> dict[str, Any]:
        """{'peak_A', 'peak_r', 'peak_A_node', 'peak_r_node', 'peak_definition'} of the
        density ``A`` (collective): on a 2D/3D mesh the maximum of the quadratic fitted to
        the nodes near the largest node value ('local fit', evaluation.local_maximum; the
        node value where the fit finds no maximum within half a node spacing of that node),
        the largest node value beside it; radial: the largest node value (round droplets
        override this: the maximum of the shell mean)."""
        value, point = global_extremum(A, "max")
        r = float(self.distance_from_centre(np.asarray(point)[None, :])[0])  # type: ignore[attr-defined]
        out = {"peak_A": value, "peak_r": r, "peak_A_node": value, "peak_r_node": r, "peak_definition": "node"}
        if A.function_space.mesh.topology.dim >= 2:
            fitted = local_maximum(A, np.asarray(point))
            if fitted is not None:
                out["peak_A"], where = fitted
                out["peak_r"] = float(self.distance_from_centre(where[None, :])[0])  # type: ignore[attr-defined]
                out["peak_definition"] = "local fit"
        return out

    def read_fields(self, folder) -> dict[str, np.ndarray]:
        """{x (n, 3), cells (m, k) node indices, A, e} at the nodes of the last
        frame a run wrote in ``folder`` (its fields.xdmf series, P1 on the mesh):
        what the independent judge of the stress suite reads."""
        return read_frame(os.path.join(folder, "fields.xdmf"), ("A", "e"))

    def outflux_per_volume(self, fields, u) -> float:
        """The flux of u out of the domain per volume, from what a run wrote: none (the
        whole boundary assembles, and mirror lines carry no flow)."""
        return 0.0

    def field_reader(self, data, name) -> Callable[[np.ndarray], np.ndarray]:
        """points (n, 3) -> the field ``name`` of a checkpoint of this geometry (the
        io.checkpoint.read_fields ``data``)."""
        raise NotImplementedError
