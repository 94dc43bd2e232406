"""Which droplet demo_merge computes a merge on, at which resolutions and tolerances, and
how its time bar is scaled: the square's scene (the defaults) and the round droplets'
(--geometry disk, ball), each on the exact reduction of its two-halo state."""

from typing import Any

from ...geometry import GEOMETRIES

#: the time bar: the family's middle run again at rtol times this (a round merge may set its own)
RTOL_FACTOR = 10.0

#: demo_merge in a round droplet (--geometry names the droplet): the exact reduction it computes (the
#: two-halo state's mirror lines x = 0 and y = 0; the ball's axis through both centres, and its
#: equator), the coarsest cells of its family (nested: the gmsh mesh refined, Geometry.family_mesh)
#: with and without --quick, and rtol: the geometry's ``merge_family``. Measured (docs/numerics.md,
#: "The merge in round droplets"): the disk's relaxation time rises from 16 to 32 cells and falls from
#: there (a family from 16 or 24 does not extrapolate); the ball's converges at order 2 from 24 cells,
#: but only at rtol 1e-5 (at 1e-4 its time error, ~3e-4, is larger than the space differences, ~1e-4);
#: its time bar is the middle run at 2 x rtol (at 3 x rtol A undershoots past the positivity check,
#: -1.5 % of max A: no answer). --quick is the default for both: the disk's family cannot start
#: coarser, nor the ball's on every gmsh (from 16 cells: 0.690498, 0.692710, 0.692972 on Debian 12;
#: 0.69366, 0.69372, 0.69320 on Debian 13, whose gmsh meshes differ: no limit; from 12: no limit)


def _family(name):
    """The merge family of the geometry called ``name`` (None: none, or no such geometry)."""
    return GEOMETRIES[name].merge_family if name in GEOMETRIES else None


def round_overrides(overrides, quick=False) -> dict[str, Any]:
    """The Case fields demo_merge runs for the user's ``overrides`` (Case fields): a round
    droplet's geometry replaced by its reduction, at its cells and rtol (its merge_family) unless
    those were given (before any Case is made: the whole 3D ball at the scene's 32 cells
    would not fit the memory check)."""
    scene = _family(overrides.get("geometry"))
    if scene is None:
        return dict(overrides)
    out = {**overrides, "geometry": scene["geometry"]}
    out.setdefault("cells", scene["quick" if quick else "cells"])
    out.setdefault("rtol", scene["rtol"])
    return out


def rtol_factor(case) -> float:
    """The factor of rtol of the time bars' runs: RTOL_FACTOR, or a round merge's own."""
    return (_family(case.geometry) or {}).get("rtol_factor", RTOL_FACTOR)


#: the order in rtol of BDF2's error in a merge time (the ball's relaxation time at 48 cells: 0.6928966,
#: 0.6929428, 0.6929749 at rtol 2e-5, 1e-5, 5e-6: 0.53)
RTOL_ORDER = 0.5


def time_bar_scale(factor) -> float:
    """The time error at rtol is the difference from the run at ``factor`` x rtol times this:
    1 / (factor^RTOL_ORDER - 1), never below 1 (at RTOL_FACTOR the difference itself)."""
    return max(1.0, 1.0 / (factor ** RTOL_ORDER - 1.0))
