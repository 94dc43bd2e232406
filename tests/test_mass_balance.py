"""Mass balance on a transient run:
d/dT int A = (boundary influx) + B |Omega| - Gamma int A.
The SUPG scheme with strong inflow data is not exactly conservative: the defect
must be small and fall at first order with h (and dT = h / (2 V0))."""

import numpy as np
import pytest

from dolfinx_halo.geometry import get_geometry
from dolfinx_halo.model import Model
from dolfinx_halo.parameters import Parameters
from dolfinx_halo.driver import RunState
from dolfinx_halo.driver.strategies import Transient
from dolfinx_halo.model.timestep import step_size


def balance_defect(geometry, cells, p):
    model = Model(get_geometry(geometry), p, cells)
    records = []

    def record(model, state):
        if not state.final:
            d = model.functionals.diagnostics()
            records.append((state.t, d["mass"], d["influx_A"], d["volume"]))

    record(model, RunState(0.0, 0, 0.0))
    Transient(dt=step_size(model, cfl=0.5), T=2.0, time_accuracy=False).run(model, [record])
    t, mass, influx, volume = map(np.array, zip(*records))
    dmass = np.diff(mass) / np.diff(t)
    rhs = influx[1:] + p.B * volume[1:] - p.Gamma * mass[1:]
    assert abs(mass[-1] / mass[0] - 1) > 0.1, "the run must be genuinely transient"
    return np.max(np.abs(dmass - rhs)) / np.max(np.abs(dmass))


@pytest.mark.parametrize("geometry", ["strip", "cylinder", "sphere"])
def test_mass_balance_on_a_transient_run(geometry):
    p = Parameters(alpha=0.1, Gamma=2.0, V0=1.0, B=0.5, M=0.5)
    coarse, fine = balance_defect(geometry, 50, p), balance_defect(geometry, 100, p)
    assert fine < 5e-3, (coarse, fine)
    assert coarse / fine > 1.8, f"defect does not fall at first order: {coarse:.3g} -> {fine:.3g}"
