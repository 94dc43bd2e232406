"""What every droplet shape provides. A geometry is one class, its concerns in one module
each: the domain itself (here: its name and dimension, its mesh, centre, radius and volume
element, which points it holds, its closed-form facts), how it is meshed and refined and
a state moved between meshes (:mod:`.meshes`), the forms' operators and spaces and the
systems' size (:mod:`.discretisation`), where actin assembles and which way the boundary
velocity points (:mod:`.boundary`), how its state is sampled, drawn and read back
(:mod:`.output`) and what demo_merge asks of it (:mod:`.merging`). How a run is solved,
probed and refined on it is the driver's policy (dolfinx_halo/driver/policy.py). Nothing
outside this package asks what kind of geometry a run has."""

from typing import Any

import numpy as np
import ufl

from .boundary import Boundary
from .discretisation import Discretisation
from .meshes import Meshes
from .merging import Merging
from .output import Output


class Geometry(Meshes, Discretisation, Boundary, Output, Merging):
    """A droplet shape on a 2D or 3D mesh (the base behaviour); the radial
    reductions override what differs. Subclasses give ``name``, ``dim``,
    ``description`` and :meth:`create_mesh` (and :meth:`holds`, :meth:`mean_influx`,
    :meth:`.output.Output.field_reader`)."""

    name = ""
    dim = 2  # dimension of the physical droplet

    @property
    def mesh_dim(self) -> int:
        """Dimension of the mesh (the physical one but for an axisymmetric meridian)."""
        return self.dim

    description = ""
    #: the fields live on the interval [0, 1] in the distance R from the centre
    #: (written to summary.json and checkpoints; never branched on outside this package)
    radial = False

    def identity(self) -> tuple[Any, ...]:
        """What makes two geometries the same (a checkpoint must match it)."""
        return (type(self).__name__, self.name)

    def family(self) -> tuple[Any, ...]:
        """The identity without what a case's parameters set (a radial mesh's layer
        grading): a given Model serves every case of its family (a sweep's points)."""
        return self.identity()

    def __eq__(self, other):
        return isinstance(other, Geometry) and self.identity() == other.identity()

    def __hash__(self):
        return hash(self.identity())

    def __repr__(self):
        return f"{type(self).__name__}{self.identity()[1:]}"

    def create_mesh(self, comm, cells) -> Any:
        """Mesh with ``cells`` cells per unit length: ``cells`` is 1 / h everywhere in
        this package (the unit radius of a droplet, the unit side of a box; a graded
        radial mesh's largest cell is 1 / cells)."""
        raise NotImplementedError

    @property
    def centre_point(self) -> np.ndarray:
        """The centre of the droplet (3 coordinates)."""
        return np.zeros(3)

    def radius(self) -> float:
        """Length of the ray from the centre to the boundary along +x."""
        return 1.0

    def distance_from_centre(self, x) -> np.ndarray:
        """|x - centre| of points x (shape (n, 3))."""
        return np.linalg.norm(np.asarray(x) - self.centre_point[None, :], axis=1)

    def distance_expression(self, ops) -> Any:
        """|x - centre| as a UFL expression on the mesh of ``ops``."""
        d = ops.x - ufl.as_vector(self.centre_point[: ops.x.ufl_shape[0]].tolist())
        return ufl.sqrt(ufl.dot(d, d))

    def volume_weight(self, x) -> np.ndarray:
        """The weight of the volume element at points x (n, 3) of the mesh: 1 on a mesh."""
        return np.ones(len(x))

    def with_extent(self, extent) -> "Geometry":
        """This geometry with another extent (box geometries only)."""
        raise ValueError(f"extent applies to box geometries, not {self.name}")

    def holds(self, x) -> np.ndarray:
        """Whether the points x (n, 3) lie in the (closed) droplet."""
        raise NotImplementedError

    def exact_density(self, params, r) -> np.ndarray | None:
        """The exact steady A at distances r from the centre where there is one (the
        inelastic network, alpha = M = 0, in a unit ball: dolfinx_halo.exact), else None."""
        return None

    def mean_influx(self, V0) -> float:
        """(1/|Omega|) int -V_b.n over the boundary, for |V_b| = V0: the exact
        supply of a unit boundary density per volume (the steady balances)."""
        raise NotImplementedError
