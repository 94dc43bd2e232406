"""Physical <-> nondimensional parameters."""

import numpy as np
import pytest

from dolfinx_halo.parameters import Parameters
from dolfinx_halo.units import DISCUSSION, PhysicalParameters

pytestmark = pytest.mark.one_process(reason="formulas only")


def test_the_discussion_values_give_the_quoted_nondimensional_ranges():
    p = DISCUSSION.nondimensional()
    # the paper: "alpha ~ 1e-1, Gamma ~ 10, and V0 ~ 1e-1"
    assert np.isclose(p.alpha, 0.1) and np.isclose(p.Gamma, 10.0) and np.isclose(p.V0, 0.1)
    s = DISCUSSION.scales()
    assert np.isclose(s["time_s"], 10.0) and np.isclose(s["velocity_m_per_s"], 2.5e-6)


def test_round_trip():
    p = Parameters(alpha=0.3, Gamma=2.5, V0=1.5, M=2.0, B=0.7)
    phys = PhysicalParameters.from_nondimensional(p, lam=0.2, eta=500.0, a0=3.0, r0=40e-6)
    q = phys.nondimensional()
    for name in ("alpha", "Gamma", "V0", "M", "B"):
        assert np.isclose(getattr(p, name), getattr(q, name)), name
    assert np.isclose(phys.v0, 1.5 * 0.2 * 40e-6) and np.isclose(phys.g, 0.3 * 500 * 0.2)
