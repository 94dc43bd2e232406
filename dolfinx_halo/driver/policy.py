"""The driver's choices on a geometry: how a run on it reaches a steady state, how a run
without an answer is probed, how far a state is refined, which mesh its growth rates are
computed on, whether its uniform start is marched. The geometry says what its domain is
(dolfinx_halo.geometry); these are what the driver and the studies do on it, chosen by the
geometry's own answers (radial or a mesh, the mesh's dimension, its kind of mesh), never by
its name: :func:`policy_for`."""

from dataclasses import dataclass
from typing import Any

from ..geometry import Geometry

#: a mesh geometry (2D/3D) is refined locally at most this many levels (each ~1.7x the nodes
#: on the square's dense centre: 3649, 6181, 10753, 18257 from 32 cells)
MAX_MESH_LEVELS = 4
#: ... and to at most this many times the nodes of the mesh asked for (the uniform doubling it
#: replaced was 4x; a level where A varies everywhere, as on a 16-cell square whose every cell
#: held a steep layer, multiplied the nodes by 4 a level: 1 GB and 20 minutes of PTC at level 4)
MAX_MESH_GROWTH = 16
#: the finest radial mesh refinement goes to
MAX_RADIAL_CELLS = 6400
#: the fewest cells a radial probe takes
PROBE_CELLS = 160


@dataclass(frozen=True)
class Policy:
    """On a 2D or 3D mesh. ``steady_solver``: the default way to a steady state (on meshes a
    factorisation of the coupled Jacobian costs ~20 time steps: unit square, 82k unknowns,
    1.7 s against 70 ms; on a 3D mesh one LU of vector P2 x P1 x P1 took 1.7 s for 8k unknowns,
    ball h = 1/4: pseudo-time there, whose time loop factorises its velocity matrix once).
    ``pseudo_time_cfl``: the Courant number of pseudo-time steps (16 did not settle on the
    square). ``probe_steps``: the most steps a probe takes (a 2D BDF2 step costs ~0.1 s: 862
    steps on the square's 16 and 32 cells took 82 s, and no probe there settled or collapsed in
    1283). ``reruns_for_time_accuracy``: a time-accurate run is judged by the same run at 2 dT
    (half the run again: not on meshes). ``grades``: refinement refines the mesh locally, where
    A varies, at most ``max_levels`` levels and ``max_growth`` times the nodes asked for
    (dolfinx_halo.driver.refinement), rather than doubling the cells. ``refines_steady``: steady runs refine by default."""

    steady_solver: str = "newton"
    pseudo_time_cfl: float = 4.0
    probe_steps: int = 300
    reruns_for_time_accuracy: bool = False
    grades: bool = True
    max_levels: int = MAX_MESH_LEVELS
    max_growth: float = MAX_MESH_GROWTH
    refines_steady: bool = True

    def newton_globalisation(self, geometry) -> tuple[str, ...]:
        """How Newton gets near a steady state from the uniform state
        (dolfinx_halo.driver.strategies.newton): the time loop first, then PTC."""
        return ("coarse", "pseudo-time", "ptc")

    def default_mesh(self, geometry, resolves_centre) -> str:
        """The kind of mesh a run takes when the case does not say (``resolves_centre``: its
        strategy takes a mesh graded toward the centre, where the geometry has one)."""
        return "uniform"

    def default_refinement(self, steady) -> str:
        """'auto' or 'off' (dolfinx_halo.driver.refinement) when a run does not say: auto for
        steady runs on 2D meshes (graded: a level is ~1.7x the nodes where a uniform doubling
        is 4x), off on 3D meshes (a level of tetrahedra costs minutes of Newton) and for
        time-accurate runs (more cells would change their time step)."""
        return "auto" if steady and self.refines_steady else "off"

    def finer_cells(self, cells, asked) -> int | None:
        """The next number of cells when a state fails a resolution check and the policy does
        not grade: twice ``cells``, or None past the cap (``asked`` the cells asked for)."""
        return None

    def growth_rates_on(self, geometry) -> Geometry:
        """The geometry whose mesh the growth rates of a steady state are computed on."""
        return geometry

    def probe_mesh(self, geometry, params) -> Geometry:
        """The geometry on the mesh a probe's time loop runs on (dolfinx_halo.driver.probe)."""
        return geometry.meshed("uniform")

    def probe_cells(self, geometry, cells) -> int | None:
        """The cells of the uniform mesh a run without an answer is probed on: the run's own
        (then twice that to confirm; a 2D time loop of thousands of steps on twice a square's
        cells took minutes). None on a 3D mesh: not probed (demo_ball --quick: 6 s to its
        answer, the probe over 10 minutes)."""
        return int(cells) if geometry.mesh_dim < 3 else None

    def start_fate(self, geometry, params, **options) -> dict[str, Any] | None:
        """What the uniform start does, marched along its characteristics
        (dolfinx_halo.start.outcome.what_the_start_does, with its ``options``), where the
        geometry has that reduction (radial ones); else None."""
        return None


@dataclass(frozen=True)
class RadialPolicy(Policy):
    """On a radial reduction (banded 1D systems: a factorisation costs little)."""

    pseudo_time_cfl: float = 16.0
    probe_steps: int = 2000
    reruns_for_time_accuracy: bool = True
    grades: bool = False

    def newton_globalisation(self, geometry) -> tuple[str, ...]:
        """Uniform mesh: PTC from the uniform state first. Graded: the uniform mesh's state at
        an eighth of the cells moved across and Newton from it ('via-uniform': a regular
        centre), else the inner end moved in a decade at a time ('deepen': PTC on [1e-2, 1],
        then Newton on each deeper mesh from the coarser state's power laws), then PTC on the
        mesh itself."""
        return ("via-uniform", "deepen", "ptc") if geometry.mesh_kind == "graded" else ("ptc", "pseudo-time")

    def default_mesh(self, geometry, resolves_centre) -> str:
        return "graded" if resolves_centre else "uniform"

    def default_refinement(self, steady) -> str:
        """Steady radial states refine by default: a doubling costs milliseconds."""
        return "auto" if steady else "off"

    def finer_cells(self, cells, asked) -> int | None:
        return 2 * cells if 2 * cells <= MAX_RADIAL_CELLS else None

    def growth_rates_on(self, geometry) -> Geometry:
        """The uniform mesh (deep graded meshes gave spurious positive rates: transport into a
        singular stagnation point)."""
        return geometry.meshed("uniform")

    def probe_mesh(self, geometry, params) -> Geometry:
        """The focused mesh (graded toward the centre, and toward R = 1 for the layer of
        ``params``): a collapse into the centre is resolved until its core is a few of its
        innermost cells wide."""
        return geometry.meshed("focused").resolving_layer(params)

    def probe_cells(self, geometry, cells) -> int:
        """Four times the run's cells, at least PROBE_CELLS: a transient piling A into the
        centre needs them (alpha 1, Gamma 0.3, V0 2.2, sphere: on 40 and 80 cells the time loop
        develops a spurious spike at the centre; on 160 it settles)."""
        return max(4 * int(cells), PROBE_CELLS)

    def start_fate(self, geometry, params, **options) -> dict[str, Any]:
        from ..start.outcome import what_the_start_does  # (numba and LLVM: ~100 MB, loaded where a march runs)

        return what_the_start_does(params, geometry.dim, radius=geometry.radius(), **options)


MESH, MESH_3D, RADIAL = Policy(), Policy(steady_solver="pseudo-time", refines_steady=False), RadialPolicy()


def policy_for(geometry) -> Policy:
    """The driver's choices on ``geometry``: a radial reduction's, a 3D mesh's, a 2D mesh's."""
    if geometry.radial:
        return RADIAL
    return MESH_3D if geometry.mesh_dim == 3 else MESH
