"""demo_merge: two steady halos side by side in the unit square merge into one (Fig. 6).

1. The steady halo of a square of edge 1/2 by Newton (alpha = 0.1, Gamma = 2.5, V0 = 1,
   M = B = 0, nu = 1), computed in the same run or read from results/cache
   (keyed by parameters and resolution).
2. Initial state of the unit square: copies of it on [0, 1/2] x [1/4, 3/4] and
   [1/2, 1] x [1/4, 3/4]; in the rest of the square, the boundary state A = 1,
   e = e_b (newly assembled, unstrained network). The meshes are the same
   crossed grids, so the copies are exact on any number of ranks.
3. The unit square evolves time-accurately (adaptive second-order BDF2 of the
   coupled system, the bdf2 strategy, at rtol) until the halos have merged and
   MERGED_FOR more time has passed (at most to T); first the same merge at
   twice the largest step (folder error_bar/), for the merge time's error bar.
4. The steady state of the merged halo by Newton from there (folder steady/):
   the time loop after the merge would only be a slow search for it.

Merge time: along the midline y = 1/2, the two halos are four ridge crossings
(maxima of A with a prominence above 2 % of the range of A there); the merge
time is the first time at which at most two remain, the two sides of the
single halo: A is sampled after every step and the time is located inside the
step on the quadratic through the last three states. merge_time_error is
|t - t_companion| / COMPANION_ERROR_RATIO (see there). Writes the run files, PNG frames A_T*.png,
steady/ (the final steady state, A_steady.png) and summary.json with
merge_time and the steady state's facts (status, peak, residual; its
stability is demo_square's, the same state).
"""

from mpi4py import MPI

from dolfinx_halo.studies.merge import MERGE_CASE, QUICK_MERGE, merge_scene

SCENE = MERGE_CASE  # 64 cells per unit length, BDF2 at rtol 1e-3 with steps <= 0.04, up to T = 20
QUICK = QUICK_MERGE


def run(case, out, comm=MPI.COMM_WORLD, log=print):
    return merge_scene(case, out, comm, log)


def in_words(summary):
    """The closing sentence: the merge time with its error bar, and the state after it."""
    if summary.get("merge_time") is None:
        return f"the halos did not merge by T = {summary.get('t_end', float('nan')):g}"
    if summary.get("merge_status") != "completed":
        return (f"the merge run is {summary.get('merge_status')} (failed checks: "
                f"{', '.join(summary.get('merge_failed_checks') or [])}): its merge time "
                f"{summary['merge_time']:.6g} is not backed")
    error = summary.get("merge_time_error")
    bar = f" +- {error:.2g} (time stepping; not converged in h, see README)" if error is not None else ""
    final = summary.get("steady_state") or {}
    state = (f"the merged halo is steady (peak A = {final['peak_A']:.3g} at r = {final['peak_r']:.3f}, Newton "
             f"residual {final['residual']:.1g})" if final.get("status") == "steady"
             else f"the state after the merge is {final.get('status')}")
    return f"the halos merged at T = {summary['merge_time']:.6g}{bar}; {state}"
