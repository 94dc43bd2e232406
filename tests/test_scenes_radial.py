"""The radial multi-run scenes end to end at --quick: their files, and the verdict
each one reports (under mpirun -n 2: demo_bulk, whose family runs as the others' do)."""

import json
import os

import pytest
from mpi4py import MPI

from dolfinx_halo.scenes import run_scene

CHECKS = {
    "demo_profile": lambda v: not v["caption_gives_halo"] and v["halo"]["location"] == "shell"
    and v["discussion"]["location"] == "edge",
    "demo_bulk": lambda v: v["flattens"] and all(v[f"B{B:g}"]["steady"] for B in (0, 0.5, 1, 2, 5)),
    "demo_drugs": lambda v: v["phalloidin"]["factor_at_centre"] == 0.3
    and v["cytochalasin"]["moves_inward_first"] and v["cytochalasin"]["factor_at_edge"] == 0.3,
    "demo_scaling": lambda v: all(v[f"nu{nu:.3g}"]["location"] == "shell" for nu in (0, 1, 1.4, 2.2, 2.5))
    and v["strip"]["location"] == "edge" and v["strip_V0_3"]["location"] == "shell",
    # the spot recovers as 1 - exp(-Gamma T) (measured 1e-16 off), the halo's shell faster (0.158 against 0.277),
    # its half time moved by 9.9e-7 from 200 to 400 cells at order 1.9, its limit within that bar; the halo
    # is stable and the uniform start reaches it
    "demo_frap": lambda v: v["regions"]["spot"]["off_turnover_only"] < 1e-12
    and abs(v["regions"]["spot"]["half_time"] - v["turnover_half_time"]) < 1e-10
    and 0.15 < v["regions"]["shell"]["half_time"] < 0.17 and v["regions"]["shell"]["half_time_error"] < 4e-6
    and 1.5 < v["regions"]["shell"]["half_time_order"] < 2.5
    and abs(v["regions"]["shell"]["half_time_limit"] - v["regions"]["shell"]["half_time"])
    < v["regions"]["shell"]["half_time_error"] and v["stable"] is True and v["reached_from_start"] is True,
}
FIGURES = {"demo_profile": "profile.png", "demo_bulk": "bulk.png", "demo_drugs": "drugs.png",
           "demo_scaling": "scaling.png", "demo_frap": "frap.png"}


#: under mpirun every scene runs its family alike (dolfinx_halo.studies.family): demo_bulk's run tells it
_FAMILY_ALIKE = pytest.mark.one_process(reason="a radial family on all ranks, as demo_bulk's")


@pytest.mark.parametrize("name", [n if n == "demo_bulk" else pytest.param(n, marks=_FAMILY_ALIKE) for n in sorted(CHECKS)])
def test_scene_quick(name, tmp_out):
    out = os.path.join(tmp_out, name)
    verdict = run_scene(name, out, quick=True, log=lambda *a: None)
    assert CHECKS[name](verdict), verdict
    if MPI.COMM_WORLD.rank == 0:
        assert os.path.getsize(os.path.join(out, FIGURES[name])) > 10_000
        with open(os.path.join(out, "verdict.json")) as f:
            assert json.load(f) == json.loads(json.dumps(verdict))
        variant = sorted(d for d in os.listdir(out) if os.path.isdir(os.path.join(out, d)))[0]
        assert os.path.exists(os.path.join(out, variant, "fields.xdmf"))
