"""Droplet shapes (see :mod:`.base` for what a geometry provides). A new shape is
one class in one file and a line in GEOMETRIES."""

from .base import Geometry
from .box import RECTANGLE, SQUARE
from .ellipse import ELLIPSE
from .gmsh import BALL, DISK, QUARTER_DISK
from .meridian import BALL_AXISYMMETRIC, HALF_BALL_AXISYMMETRIC
from .quarter import QUARTER_SQUARE
from .radial import CYLINDER, SPHERE, STRIP

GEOMETRIES = {g.name: g for g in (STRIP, CYLINDER, SPHERE, SQUARE, RECTANGLE, QUARTER_SQUARE, DISK, QUARTER_DISK, BALL,
                                     BALL_AXISYMMETRIC, HALF_BALL_AXISYMMETRIC, ELLIPSE)}


#: the radial reductions (strip, cylinder, sphere): the geometries whose ``radial`` is true
RADIAL = tuple(name for name, g in GEOMETRIES.items() if g.radial)


def get_geometry(name) -> Geometry:
    try:
        return GEOMETRIES[name]
    except KeyError:
        raise ValueError(f"unknown geometry {name!r}; choose from {', '.join(GEOMETRIES)}") from None


__all__ = ["GEOMETRIES", "Geometry", "RADIAL", "get_geometry"]
