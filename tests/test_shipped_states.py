"""The small states shipped with the package (demo_merge's small squares): each family's is
still the entry its Case would compute (none stale), and a shipped state is the one the
model computes now."""

import os
from dataclasses import replace

import numpy as np
import pytest
from mpi4py import MPI

from dolfinx_halo.io import cache
from dolfinx_halo.io.checkpoint import lookup, read_fields
from dolfinx_halo.studies.merge import MERGE_CASE, family
from dolfinx_halo.studies.merge.run import small_case, small_state

FAMILIES = {"default": MERGE_CASE, "quick": replace(MERGE_CASE, cells=16)}


def _smalls(case):
    return {small.cells: small for small in (small_case(job[2]) for job in family(case))}


@pytest.mark.one_process(reason="reads files")
def test_every_family_reads_its_small_states_from_the_package():
    for label, case in FAMILIES.items():
        for cells, small in _smalls(case).items():
            assert cache.shipped(f"small_{small.geometry}", small.to_dict(), even_off=True), (label, cells)
    assert len(os.listdir(cache.SHIPPED)) == 4  # nothing shipped that no family reads


@pytest.mark.parametrize("cells", [16, 32])
def test_a_shipped_state_is_the_one_computed_now(cells, tmp_out, monkeypatch):
    monkeypatch.setenv(cache.ENV, "off")
    small = _smalls(FAMILIES["quick"])[cells]
    shipped = cache.shipped(f"small_{small.geometry}", small.to_dict(), even_off=True)
    job = next(job for job in family(FAMILIES["quick"]) if small_case(job[2]).cells == cells)
    computed = small_state(job[2], str(tmp_out), MPI.COMM_WORLD, lambda *a, **k: None)
    new, old = read_fields(computed, MPI.COMM_WORLD), read_fields(shipped, MPI.COMM_WORLD)
    for name in ("A", "e"):
        x, values = new[name]
        assert np.allclose(lookup(*old[name], x), values, rtol=1e-8, atol=1e-10), name
