"""`bench --quick`: work-precision of the steady solvers on the alpha = 0 closed
form and on the halo against its self-converged reference, and the merge time
over the time step. Timings are reported, never asserted; the observed orders
and the nested-mesh error are."""

import csv
import json
import os

import numpy as np
import pytest

from conftest import run_cli
from dolfinx_halo.convergence import richardson
from dolfinx_halo.studies.bench.steady import nested_l2_error


@pytest.mark.one_process(reason="numpy only")
def test_nested_error_is_exact_for_fields_the_coarse_mesh_holds():
    """A P2 field on 4 cells is a P2 field on 8: no distance; a P1 field against x^2
    has the closed-form error of linear interpolation."""
    x4, x8 = np.linspace(0, 1, 9), np.linspace(0, 1, 17)
    f = lambda x: 1 + x + 3 * x ** 2  # noqa: E731
    assert nested_l2_error((x4, f(x4)), 2, (x8, f(x8)), 2, 1) < 1e-14
    xc = np.linspace(0, 1, 3)  # P1 on 2 cells against x^2 (exactly P2 on 4)
    err = nested_l2_error((xc, xc ** 2), 1, (x4, x4 ** 2), 2, 1)
    h = 0.5  # int over a cell of (interp - x^2)^2 = h^5 / 30; 2 cells; |x^2|^2 = 1/5
    assert np.isclose(err, np.sqrt(2 * h ** 5 / 30 / 0.2))


@pytest.mark.one_process(reason="numpy only")
def test_richardson_recovers_limit_and_order():
    values = [1.0 + 0.3 * h ** 2 for h in (0.4, 0.2, 0.1)]
    limit, order = richardson(values, 2.0)
    assert np.isclose(limit, 1.0) and np.isclose(order, 2.0)
    # differences that do not shrink (the ridge count over h: 1.91, 2.68, 3.44) extrapolate to nothing,
    # nor does a series with a member its checks do not back
    assert richardson([1.91, 2.68, 3.44], 2.0)[0] is None
    assert richardson(values[:2] + [None], 2.0) == (None, None)


@pytest.mark.slow
@pytest.mark.serial
def test_quick_bench_writes_its_table_and_the_orders_hold(tmp_path):
    proc = run_cli("bench", "--quick", "--out", tmp_path / "b")
    assert proc.returncode == 0, proc.stderr
    with open(tmp_path / "b" / "bench.csv") as f:
        rows = list(csv.DictReader(f))
    steady = [r for r in rows if not r["case"].startswith(("merge", "fit"))]
    assert len(steady) == 3 * 3 * 3 + 2 + 3 * 3  # alpha0: geometries x methods x resolutions, disk 2; halo: 3 x 3
    for row in steady:
        assert row["status"] == "steady", row  # every number comes from a certified state
        assert float(row["error"]) > 0 and float(row["solve_s"]) > 0
        if row["order"]:
            # SUPG P1: 2; P2: 3 (the graded unstructured disk: 1.74 from h = 1/8 to 1/16, error 1.1e-3 at
            # 1/16; the uniform one was 1.87, 2.6e-3)
            low = 2.8 if row["method"].endswith("P2") else (1.65 if row["case"] == "alpha0 disk" else 1.9)
            assert float(row["order"]) > low, row
    # the factorisation changes the time, never the answer
    halo = {(r["method"], r["cells"]): float(r["error"]) for r in steady if r["case"] == "halo sphere"}
    for cells in ("20", "40", "80"):
        assert np.isclose(halo[("newton P1", cells)], halo[("newton P1 mumps", cells)], rtol=1e-6)
    summary = json.loads((tmp_path / "b" / "summary.json").read_text())
    assert 0 < summary["halo_reference"]["error_estimate"] < 1e-8
    merge = [r for r in rows if r["case"].startswith("merge")]
    assert len(merge) == 9 and all(r["status"] == "completed" for r in merge)
    limits = summary["merge_time"]
    # the merge time converges in h (observed order 1.86 measured; 1.71-1.86 over the scene's families), to
    # the limit of the finer family (demo_merge's default, 32 / 64 / 128 cells: 0.95341 +- 0.0027, README)
    # within both bars (this family's, demo_merge --quick's: 0.0060)
    assert limits["h"]["observed_order"] > 1.5 and abs(limits["h"]["extrapolated"] - 0.95341) < 0.0060 + 0.0027
    # backward Euler's merge time converges at first order in dT; BDF2's moves less over its whole
    # range of rtol (64x) than Euler's over dT (4x), and lies closer to Euler's limit than Euler's best
    assert 0.9 < limits["backward Euler"]["observed_order"] < 1.1  # measured 0.990
    bdf2 = [r for r in merge if r["case"] == "merge rtol"]
    euler = [r for r in merge if r["case"] == "merge backward Euler"]
    spread = lambda rs: max(float(r["value"]) for r in rs) - min(float(r["value"]) for r in rs)  # noqa: E731
    assert spread(bdf2) < spread(euler)
    limit = limits["backward Euler"]["extrapolated"]
    assert abs(float(bdf2[-1]["value"]) - limit) < abs(float(euler[-1]["value"]) - limit)
    # the fit of a noise-free profile made on 800 cells: its error is the fit's mesh's, and falls with h
    fitted = [r for r in rows if r["case"] == "fit sphere"]
    assert [r["cells"] for r in fitted] == ["50", "100"] and all(r["status"] == "fitted" for r in fitted)
    assert float(fitted[1]["error"]) < min(float(fitted[0]["error"]), 1e-3)
    assert os.path.getsize(tmp_path / "b" / "bench.png") > 10_000
    assert "time to error" in proc.stdout
