"""The merge scene's answer from its families' runs: Richardson limits, observed orders and error
bars (space, time, far field), summary.json's keys and the scene's sentence."""

from typing import Any

from ...convergence import backed, richardson
from .droplets import rtol_factor, time_bar_scale
from .observables import CENTRE_LEVEL, RELAX_LEVEL


def _extrapolate(values, ratio=2.0):
    limit, order = richardson(values, ratio)
    finest = values[-1] if values else None
    return limit, order, (abs(limit - finest) if limit is not None and finest is not None else None)


def summarize_families(case, rows) -> dict[str, Any]:
    """summary.json: the finest relaxation run's summary with both families, their
    limits, observed orders and error bars (space, time, total)."""
    relax = sorted((r for r in rows if r["name"].startswith("relax")), key=lambda r: r["cells"])
    bar_run = next(r for r in rows if r["name"] == "time_bar")
    centre = sorted((r for r in rows if r["name"].startswith("centre")), key=lambda r: r["level"])
    limit, order, space = _extrapolate(backed(relax))
    same = next(r for r in relax if r["cells"] == bar_run["cells"])
    scale = time_bar_scale(rtol_factor(case))
    time_bar = (scale * abs(bar_run["value"] - same["value"]) if None not in (bar_run["value"], same["value"])
                and bar_run["status"] == "completed" else None)
    c_bar_run = next((r for r in centre if r["name"].endswith("_time_bar")), None)
    c_far_run = next((r for r in centre if r["name"].endswith("_far_field")), None)
    checks = [r for r in (c_bar_run, c_far_run) if r is not None]
    centre = [r for r in centre if r not in checks]
    c_backed = backed(centre)
    c_limit, c_order, c_space = _extrapolate(c_backed)
    c_far = (abs(c_far_run["value"] - centre[-1]["value"]) if c_far_run and centre and None not in
             (c_far_run["value"], centre[-1]["value"]) and c_far_run["status"] == "completed" else None)
    if c_space is not None:  # its levels refine the centre only: the last level's change and the far field count
        c_space = c_space + abs(c_backed[-1] - c_backed[-2]) + c_far if c_far is not None else None
    c_time = (scale * abs(c_bar_run["value"] - centre[-1]["value"]) if c_bar_run and centre and None not in
              (c_bar_run["value"], centre[-1]["value"]) and c_bar_run["status"] == "completed" else None)
    c_total = c_space + c_time if None not in (c_space, c_time) else None
    # a centre run that failed (diverged, checks failed, no event by its end) is a failure of the scene
    c_failed = [{"name": r["name"], "status": r["status"], "error": r.get("error") or "no centre event"}
                for r in [*centre, *checks] if r["status"] != "completed"
                or r["value"] is None]
    c_status = "failed" if c_failed else ("completed" if c_total is not None else "no_limit")
    summary = dict(relax[-1]["summary"] or {})
    steady = relax[-1]["steady"] or {}
    total = space + time_bar if None not in (space, time_bar) else None
    summary.update(
        merge_time=limit, merge_time_error=total, merge_time_error_space=space, merge_time_error_time=time_bar,
        merge_time_order=order, merge_time_rule=f"relaxation: the first T at which ||A(T) - A_inf||_1 < "
        f"{RELAX_LEVEL:g} ||A_inf||_1, A_inf the merged steady state on the same mesh; Richardson over "
        f"{', '.join(str(r['cells']) for r in relax)} cells",
        merge_time_runs=[{k: r[k] for k in ("name", "cells", "rtol", "value", "status", "wall_s", "unknowns")}
                         for r in [*relax, bar_run]],
        ridge_merge_time=c_limit, ridge_merge_time_error=c_total, ridge_merge_time_error_space=c_space,
        ridge_merge_time_error_time=c_time, ridge_merge_time_error_far_field=c_far, ridge_merge_time_order=c_order,
        ridge_merge_time_rule=f"the middle ridge: the first T at which A at the centre < {CENTRE_LEVEL:g} max A on "
        f"the line through both halo centres, on meshes graded toward the centre (levels "
        f"{', '.join(str(r['level']) for r in centre)}); Richardson over the levels, the space bar the "
        f"extrapolation's step plus the last level's change plus the far field's (the finest level's run on "
        f"levels graded from twice the cells)",
        ridge_merge_time_runs=[*centre, *checks],
        ridge_merge_status=c_status, ridge_merge_failed_runs=c_failed,
        ridge_count_merge_times={r["name"]: r["ridge_count"] for r in [*relax, *centre]},
        merge_status="completed" if limit is not None and total is not None else "unresolved",
        steady_state={k: steady.get(k) for k in ("status", "solver", "residual", "newton_iterations", "peak_r",
                                                 "peak_A", "centre_A", "min_A", "message", "solve_wall_s",
                                                 "failed_checks")})
    # an answer when the merge time is backed, the merged state found and no centre run failed (exit
    # status 0; a centre family whose runs all completed without a limit is said so in words)
    answer = summary["merge_status"] == "completed" and steady.get("status") == "steady" and not c_failed
    summary["status"], summary["steady"] = ("completed" if answer else "unresolved"), bool(steady.get("steady"))
    return summary


def merge_in_words(summary) -> str:
    """The scene's answer in one line."""
    t, bar = summary.get("merge_time"), summary.get("merge_time_error")
    if t is None or bar is None:
        runs = ", ".join(f"{r['cells']}: {r['value']} ({r['status']})" for r in summary.get("merge_time_runs", []))
        return f"the merge time is not backed (no converged limit over the resolutions: {runs})"
    words = (f"the halos merged (A within {100 * RELAX_LEVEL:g} % of the merged halo) at T = {t:.4f} +- {bar:.2g} "
             f"(space {summary['merge_time_error_space']:.1g}, time {summary['merge_time_error_time']:.1g}; "
             f"order {summary['merge_time_order']:.2g} in h)")
    c, cbar = summary.get("ridge_merge_time"), summary.get("ridge_merge_time_error")
    failed = summary.get("ridge_merge_failed_runs")
    if failed:
        words += "; the middle ridge's time FAILED (" + ", ".join(
            f"{r['name']}: {r['status']}, {r['error']}" for r in failed) + ")"
    elif c is not None and cbar is not None:
        words += f"; their middle ridge vanished at T = {c:.3f} +- {cbar:.2g}"
    else:
        values = ", ".join(f"{r['value']:.4g}" for r in summary.get("ridge_merge_time_runs", [])
                           if not r["name"].endswith(("_time_bar", "_far_field")))
        words += f"; their middle ridge's time has no limit over the levels ({values})"
    final = summary.get("steady_state") or {}
    if final.get("status") == "steady":
        words += (f"; the merged halo is steady (peak A = {final['peak_A']:.3g} at r = {final['peak_r']:.3f}, Newton "
                  f"residual {final['residual']:.1g})")
    if summary.get("geometry"):
        words += f" [computed on the {summary['geometry']}]"
    return words
