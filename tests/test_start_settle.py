"""When the march calls a start settled, and when a dense cell blows up: the parcels at rest,
the core inside R_CORE, the parabola over birth times."""

import numpy as np
import pytest

from dolfinx_halo.start.cells import Cells
from dolfinx_halo.start.characteristics import lowest
from dolfinx_halo.start.outcome import R_CORE, Watch

formulas = pytest.mark.one_process(reason="numpy on every rank alike")


def _sample(t, parcels):
    """A Watch sample (t, {age: (A, e, birth, outer R)}, C, core, mass) of parcels (birth, A, R)
    born every unit of time."""
    return t, {int(t - b): (A, 1.0, b, R) for b, A, R in parcels}, 0.0, None, np.ones(2)


@formulas
def test_a_parcel_at_rest_is_steady_where_it_is():
    """A flowing part steady at each age, an old parcel at rest in a cavity (born 0) and one
    piled on a shell (born 1): at t1 the shell's parcel has the age the cavity's had at t0 (no
    partner of its age), yet nothing changes: settled. The shell's parcel still growing: not."""
    watch = Watch(3, 1.0, 1.0, lambda s: 0.0)
    flowing = lambda t: [(t - k, float(k), 1.0 - 0.05 * k) for k in range(1, 6)]  # A = age
    rest = [(0.0, 0.5, 0.3), (1.0, 7.0, 0.95)]
    watch.last = _sample(10.0, flowing(10.0) + rest)
    assert watch._rate(_sample(11.0, flowing(11.0) + rest)) < 1e-12
    watch.last = _sample(10.0, flowing(10.0) + rest)
    growing = [(0.0, 0.5, 0.3), (1.0, 7.7, 0.95)]
    assert watch._rate(_sample(11.0, flowing(11.0) + growing)) > 0.05


@formulas
def test_the_core_inside_R_CORE_is_not_waited_for():
    """A singular centre concentrates for ever: cells whose outer edge is inside R_CORE (and the
    initial material there) are left out of the settling rate."""
    w_core = (0.5 * R_CORE) ** 3
    vol = np.array([w_core, 0.5 - w_core, 0.3, 0.2, 0.0])
    s = Cells(5.0, vol.copy(), np.array([1e3, 1.0, 1.0, 1.0, 0.0]), np.ones(5), np.zeros(5, bool),
              np.array([0.0, 1.0, 2.0, 3.0, 4.0]))
    watch = Watch(3, 1.0, 1.0, lambda s: 0.0)
    _, held, _, core, _ = watch._by_age(s)
    assert sorted(held) == [2, 3, 4] and core is None  # (cell 0 inside R_CORE; 4: the boundary cell)
    s.x[0] = (2.0 * R_CORE) ** 3
    s.x[1] = 0.5 - s.x[0]
    assert watch._by_age(s)[3] is not None


@formulas
def test_the_parabola_over_unequal_births_is_no_blow_up():
    """Across a merged cell the birth times are unequal and the parabola through three cells can
    dip below 0 (a stress case's spurious shell 'blow-up'): the cell's own 1 / A is taken. Over
    equal births the parabola's minimum is."""
    u = np.array([0.0903, 0.06091, 0.06089, 0.459, 0.0])
    born = np.array([0.41, 0.5598, 0.6718, 0.7091, 0.75])
    s = Cells(0.8, np.ones(5), u.copy(), np.ones(5), np.array([True, True, True, True, False]), born)
    j, u_min = lowest(s)
    assert j == 2 and u_min == 0.06089
    s.born = np.array([0.0, 0.1, 0.2, 0.3, 0.4])
    s.a = np.array([(tau - 0.15) ** 2 + 0.01 for tau in (0.0, 0.1, 0.2, 0.3)] + [0.0])
    j, u_min = lowest(s)
    assert j in (1, 2) and u_min == pytest.approx(0.01, rel=1e-9)
