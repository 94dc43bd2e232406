"""What demo_merge asks a droplet: where its two halos go and, for a round droplet, the
exact reduction the merge is computed on with the resolutions and tolerances measured
for it (dolfinx_halo/studies/merge/droplets.py reads them; no study branches on a
geometry's name)."""

from typing import Any


class Merging:
    """A droplet's two-halo layout and merge family (none by default)."""

    #: demo_merge in this droplet, where it is a round one: the exact reduction the merge is computed
    #: on, its family's coarsest cells (and with --quick), rtol and, where its own, the time bar's rtol
    #: factor (None: the square's scene; what was measured: studies/merge/droplets.py)
    merge_family: dict | None = None

    def two_halos(self) -> dict[str, Any] | None:
        """How demo_merge lays out its two halos in this droplet: {'geometry', 'extent'}
        of the small droplet whose steady halo is copied, 'centres' (two points, 3
        coordinates) its copies' centres go to, and 'cells' of the small state (None:
        the merge's own, on the same grid). None: the geometry has no such layout."""
        return None
