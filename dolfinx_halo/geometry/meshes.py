"""How a droplet is meshed and refined, and how a state moves between its meshes: the
meshing half of :class:`.base.Geometry` (the base behaviour of structured or gmsh
meshes; the radial reductions override it with their uniform, graded and focused
interval meshes)."""

from typing import Any, Self

from ..evaluation import transfer_p1


class Meshes:
    """The kinds of mesh of a droplet, their resolution and the move of a state to
    another mesh."""

    #: the kind of mesh ('uniform'; radial geometries also have 'graded')
    mesh_kind = "uniform"

    def meshed(self, mesh_kind) -> Self:
        """This geometry on another kind of mesh."""
        if mesh_kind != "uniform":
            raise ValueError(f"{self.name} has only the uniform mesh, not {mesh_kind!r}")  # type: ignore[attr-defined]
        return self

    def resolving_layer(self, params) -> Self:
        """This geometry with a mesh graded toward the assembling boundary for the
        layer of ``params``, where it has such a mesh (the radial graded one)."""
        return self

    #: the inner end of a mesh that leaves out the centre (None: it reaches it)
    inner_end = None

    def core_radius(self, cells, core_cells) -> float:
        """The radius of the centre core checks leave out: ``core_cells`` cells (a singular
        centre over- and undershoots over a fixed number of cells of a uniform mesh)."""
        return core_cells / cells

    def h_boundary(self, cells) -> float:
        """Cell size at the assembling boundary (the meshes are uniform)."""
        return 1.0 / cells

    def family_mesh(self, comm, cells, doublings) -> Any:
        """The mesh of a family of resolutions (cells * 2^doublings) whose error falls
        smoothly, for an extrapolation: create_mesh's (structured meshes nest)."""
        return self.create_mesh(comm, cells * 2 ** doublings)  # type: ignore[attr-defined]  # (a mixin of Geometry)

    def transfer(self, source, target) -> bool:
        """Start the Model ``target`` (another mesh of this geometry) from the
        state of ``source``: A and e interpolated (P1 on triangles; the caller
        solves for V); returns False when it is not moved (tetrahedra: the
        target keeps its uniform initial state)."""
        if not (self.moves_states(source) and self.moves_states(target)):
            return False
        transfer_p1(source.A, target.A)
        transfer_p1(source.e, target.e)
        target.commit()
        return True

    def moves_states(self, model) -> bool:
        """Whether :meth:`transfer` moves a state from or to ``model`` (P1 on triangles)."""
        return model.mesh.topology.dim == 2 and model.degree == 1
