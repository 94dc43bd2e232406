"""The merge scene's report (dolfinx_halo.studies.merge): a failed centre-event run is
a failure of the scene (summary, exit status 3, its last line), never a silently missing
ridge time; a centre family without a limit is said so. The runs are stand-ins with
known values (the scene's own bookkeeping is what is tested: demo_merge itself runs in
tests/test_scenes_meshes.py)."""

import pytest
import json
import os

from mpi4py import MPI

import dolfinx_halo.studies.merge as merge
from dolfinx_halo.cli import main
from dolfinx_halo.io import signals
from dolfinx_halo.solvers import SolverError

STEADY = {"status": "steady", "steady": True, "peak_A": 2.0, "peak_r": 0.2, "residual": 1e-12}


def relax_row(name, cells, value, rtol=1e-4):
    return {"name": name, "cells": cells, "rtol": rtol, "value": value, "ridge_count": None,
            "status": "completed", "steady_status": "steady", "wall_s": 0.0, "unknowns": 0, "summary": {},
            "steady": STEADY}


def centre_row(level, value, status="completed", bar=False, far=False):
    """A centre run; ``bar``: the time bar's, ``far``: the far field's (levels from twice the cells)."""
    suffix = "_time_bar" if bar else ("_far_field" if far else "")
    return {"name": f"centre_level{level}" + suffix, "level": level, "rtol": 1e-4,
            "h_min": 1e-4, "value": value, "ridge_count": None, "status": status, "unknowns": 0, "wall_s": 0.0}


def relax_family(t=0.95):
    """Values t + 0.5 / cells^2 at 16, 32, 64 cells (order 2, limit t) and a time bar."""
    rows = [relax_row(f"relax_{n}", n, t + 0.5 / n ** 2) for n in (16, 32, 64)]
    return rows + [relax_row("time_bar", 32, t + 0.5 / 32 ** 2 + 1e-4, rtol=1e-3)]


@pytest.mark.one_process(reason="summaries of stand-in rows")
def test_a_converged_centre_family_gives_the_ridge_time_and_an_answer():
    centre = [centre_row(k, 5.95 + 0.1 / 4 ** k) for k in (1, 2, 3)] + [centre_row(3, 5.95 + 0.1 / 64 + 1e-4, bar=True),
                                                                      centre_row(3, 5.95 + 0.1 / 64 - 3e-4, far=True)]
    summary = merge.summarize_families(merge.MERGE_CASE, relax_family() + centre)
    assert summary["status"] == "completed" and summary["ridge_merge_status"] == "completed"
    assert summary["ridge_merge_time_error_far_field"] == pytest.approx(3e-4)
    # the space bar: the extrapolation's step, the last level's change and the far field's
    step = 0.1 * (1 / 16 - 1 / 64)  # the last level's change; the extrapolation's is a third of it (order 2)
    assert summary["ridge_merge_time_error_space"] == pytest.approx(step / 3 + step + 3e-4)
    assert abs(summary["ridge_merge_time"] - 5.95) < 1e-12 and summary["ridge_merge_failed_runs"] == []
    assert abs(summary["merge_time"] - 0.95) < 1e-12
    assert "their middle ridge vanished at T = 5.950" in merge.merge_in_words(summary)


@pytest.mark.one_process(reason="summaries of stand-in rows")
def test_a_centre_family_without_a_limit_is_said_so():
    """The quick scene's levels (README: 5.910, 5.983, 5.948) have no limit: the line says so."""
    centre = [centre_row(k, v) for k, v in ((1, 5.910), (2, 5.983), (3, 5.948))] + [centre_row(3, 5.95, bar=True),
                                                                                    centre_row(3, 5.95, far=True)]
    summary = merge.summarize_families(merge.MERGE_CASE, relax_family() + centre)
    assert summary["ridge_merge_status"] == "no_limit" and summary["ridge_merge_time"] is None
    assert summary["status"] == "completed"  # the merge time is the scene's answer
    assert "their middle ridge's time has no limit over the levels (5.91, 5.983, 5.948)" in merge.merge_in_words(summary)


@pytest.mark.one_process(reason="summaries of stand-in rows")
def test_a_centre_run_that_ends_unresolved_fails_the_scene():
    centre = [centre_row(1, 5.9), centre_row(2, None, status="unresolved"), centre_row(3, 5.95),
              centre_row(3, 5.95, bar=True), centre_row(3, 5.95, far=True)]
    summary = merge.summarize_families(merge.MERGE_CASE, relax_family() + centre)
    assert summary["status"] == "unresolved" and summary["ridge_merge_status"] == "failed"
    assert [r["name"] for r in summary["ridge_merge_failed_runs"]] == ["centre_level2"]
    assert "the middle ridge's time FAILED (centre_level2: unresolved" in merge.merge_in_words(summary)


def test_a_failing_centre_run_is_reported_by_the_command_with_exit_status_3(monkeypatch, capsys, tmp_out):
    """demo_merge end to end through the command line, its runs stand-ins: the centre
    family's solve raises (on 2 ranks in a group of its own, the relaxation runs in the
    other), the scene ends 'unresolved', exit status 3, the reason in its last line."""
    def relax(name, case, out, comm, log, finest, coarsest):
        return next(r for r in relax_family() if r["name"] == name)

    def centre(case, out, comm, log):
        raise SolverError("Newton diverged on level 12")

    monkeypatch.setattr(merge.scene, "small_state", lambda *a, **k: None)
    monkeypatch.setattr(merge.scene, "relax_run", relax)
    monkeypatch.setattr(merge.scene, "centre_family", centre)
    monkeypatch.setattr(signals, "install", lambda: None)  # pytest keeps its own SIGINT
    out = os.path.join(tmp_out, "merge")
    assert main(["demo_merge", "--quick", "--out", out]) == 3
    if MPI.COMM_WORLD.rank == 0:
        last = capsys.readouterr().out.strip().splitlines()[-1]
        assert "the middle ridge's time FAILED (centre: diverged, Newton diverged on level 12)" in last, last
        with open(os.path.join(out, "summary.json")) as f:
            summary = json.load(f)
        assert summary["status"] == "unresolved" and summary["ridge_merge_status"] == "failed"


def test_the_small_square_is_cached_by_its_case_and_never_with_the_cache_off(monkeypatch, tmp_out):
    """The scene's user cache (dolfinx_halo.io.cache): DOLFINX_HALO_CACHE=off computes the
    small square's state and stores nothing; on, the first call stores it, the next reads it
    (here with nothing shipped); with the package's shipped state, an empty cache reads that."""
    from dataclasses import replace

    from dolfinx_halo.io import cache
    from dolfinx_halo.studies.merge.run import small_state

    case, xdg, said = replace(merge.MERGE_CASE, cells=16), os.path.join(tmp_out, "xdg"), []
    monkeypatch.setenv("XDG_CACHE_HOME", xdg)
    first = small_state(case, os.path.join(tmp_out, "shipped"), MPI.COMM_WORLD, said.append)
    assert os.path.dirname(first) == cache.SHIPPED and any("as shipped" in line for line in said)
    assert not os.path.exists(xdg)  # a shipped state is read in place, not copied
    monkeypatch.setattr(cache, "SHIPPED", os.path.join(tmp_out, "nothing_shipped"))
    monkeypatch.setenv("DOLFINX_HALO_CACHE", "off")
    small_state(case, os.path.join(tmp_out, "off"), MPI.COMM_WORLD, said.append)
    assert any("computing the steady halo" in line for line in said) and not os.path.exists(xdg)
    monkeypatch.delenv("DOLFINX_HALO_CACHE")
    small_state(case, os.path.join(tmp_out, "on"), MPI.COMM_WORLD, said.append)
    (entry,) = os.listdir(os.path.join(xdg, "dolfinx_halo"))
    said.clear()
    again = small_state(case, os.path.join(tmp_out, "again"), MPI.COMM_WORLD, said.append)
    assert again == os.path.join(xdg, "dolfinx_halo", entry) and entry.startswith("small_square_")
    assert any("from the cache" in line for line in said) and not any("computing" in line for line in said)


def test_each_resolution_gets_its_own_small_state_in_any_order(monkeypatch, tmp_out):
    """The families' small squares computed finest first into one output folder (the scene's
    order, the cache off): each returned checkpoint holds its own resolution's state (they
    shared one folder, whose latest checkpoint was the finer one's: the 32-cell merge started
    from the 128-cell state interpolated and failed its positivity check at step 1)."""
    from dataclasses import replace

    from dolfinx_halo.io.checkpoint import read_fields
    from dolfinx_halo.studies.merge.run import small_state

    monkeypatch.setenv("DOLFINX_HALO_CACHE", "off")
    out = os.path.join(tmp_out, "smalls")
    sizes = {cells: len(read_fields(small_state(replace(merge.MERGE_CASE, cells=cells), out, MPI.COMM_WORLD,
                                                lambda *a, **k: None), MPI.COMM_WORLD)["A"][1])
             for cells in (32, 16, 8)}
    assert sizes == {32: 17 ** 2 + 16 ** 2, 16: 9 ** 2 + 8 ** 2, 8: 5 ** 2 + 4 ** 2}  # the crossed grid of edge 1/2: vertices and centres


def test_the_merge_families_are_dealt_to_groups_sized_by_their_work():
    """demo_merge's five runs (relative costs 64, 40, 8, 4.8, 1): on 2 ranks one each way (the
    128-cell run alone, the rest on the other rank); with ranks to spare the costly runs get
    groups of several ranks; every rank is in one group, every run in one."""
    from dolfinx_halo.schedule import plan_groups
    from dolfinx_halo.studies.merge import MERGE_CASE, SCALING, family

    def plan(weights, size):
        return plan_groups(weights, size, SCALING)
    weights = [job[3] for job in family(MERGE_CASE)]
    assert weights[0] == max(weights)
    assert plan(weights, 1) == ([1], [0] * 5)
    assert plan(weights, 2) == ([1, 1], [0, 1, 1, 1, 1])
    for size in (4, 8, 16):
        sizes, where = plan(weights, size)
        assert sum(sizes) == size and sorted(set(where)) == list(range(len(sizes)))
        assert sizes[where[0]] >= 2  # the 128-cell run shares its mesh
        assert where.count(where[0]) == 1  # ... and runs alone
