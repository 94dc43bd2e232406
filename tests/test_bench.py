"""`bench --quick`: work-precision of the steady solvers on the alpha = 0 closed
form. Timings are reported, never asserted; the observed orders are."""

import csv
import os

import pytest

from conftest import run_cli


@pytest.mark.serial
def test_quick_bench_writes_its_table_and_the_orders_hold(tmp_path):
    proc = run_cli("bench", "--quick", "--out", tmp_path / "b")
    assert proc.returncode == 0, proc.stderr
    with open(tmp_path / "b" / "bench.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 3 * 3 * 3  # geometries x methods x resolutions
    for row in rows:
        assert row["status"] == "steady", row  # every number comes from a certified state
        assert float(row["error"]) > 0 and float(row["solve_s"]) > 0
        if row["order"]:
            low = 2.8 if row["method"].endswith("P2") else 1.9  # SUPG P1: 2; P2: 3
            assert float(row["order"]) > low, row
    assert os.path.getsize(tmp_path / "b" / "bench.png") > 10_000
    assert "solve time to error" in proc.stdout
