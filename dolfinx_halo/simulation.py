"""One run of a Case: build the model, run the case's strategy, refine where a
steady state needs it, and write summary.json, profile.csv, the field series
and checkpoints into a folder; and resuming such a run from its checkpoint.

    from dolfinx_halo import Case, Parameters, run
    result = run(Case(geometry="sphere", cells=200, steady=True, params=Parameters(Gamma=2.5)))
    result.status, result.summary["peak_A"], result.profile["r"], result.profile["A"]
"""

import os
import time
from dataclasses import replace

from mpi4py import MPI

from .case import read_case
from .driver.probe import diagnose, rescue
from .driver.probe import diagnosis_in_words
from .driver.policy import policy_for
from .driver.refinement import PTC_MAX_CELLS, mesh_in_words, policy, refine, wants_refinement
from .driver.result import NO_ANSWER, Result
from .driver.start import check_start, march_diagnosis, start_in_words
from .io.checkpoint import checkpoint_identity, identity, read_checkpoint
from .io.progress import Progress
from .io.progress import verbosity as progress_verbosity
from .io.runfolder import FolderError, RunFolder
from .report import centre_power_law, failure_line, profile_columns, summarize


def run(case, out=None, comm=MPI.COMM_WORLD, observers=(), log=print, initial_state=None, model=None, mesh=None,
        starts=None, finer=None) -> Result:
    """Run ``case``; with ``out`` (a path or a RunFolder), write its files there. Returns the Result
    with ``summary`` (summary.json's dict), ``profile`` (the profile columns,
    rank 0), ``model`` (holding the final state) and ``case`` (the case as
    run: refinement may have changed its cells). ``initial_state(model)``
    replaces the uniform initial state (a steady search then starts from it);
    ``model``, a Model of this case's discretisation, goes on from the state it
    holds (the end of an earlier run), at the case's parameters: nothing is
    built or compiled again (its mesh serves every case of its family:
    Geometry.family); ``mesh``, a mesh of the case's geometry to use
    instead of its own (a locally refined one). The studies go this one road:
    ``starts``, converged neighbours [(Parameters, state of ``model``)], nearest
    first (maybe none yet), make a steady search the continuation from them;
    ``finer`` (cells -> Model) keeps refinement's finer Models for the next case,
    whose PTC from the uniform state then stops at PTC_MAX_CELLS.
    ``Result.found_first``: the search found its state on ``model`` itself
    (before refinement: a sweep continues from it)."""
    wall0 = time.perf_counter()
    folder = RunFolder.of(out, comm)
    given = model is not None
    if not given:
        model = case.model(comm, mesh=mesh)
    else:
        mine = (model.geometry.family(), model.cells, model.degree, model.vdegree)
        asked = (case.geometry_object().family(), case.cells, case.degree, case.velocity_degree())
        if mine != asked:
            raise ValueError(f"the given model {mine} is not this case's discretisation {asked}")
        model.update_parameters(case.params)
    folder.write_case(case.to_dict())  # validated, and the model built
    if initial_state is not None:
        initial_state(model)
        model.solve_velocity()
    start = "current" if initial_state is not None or given else "uniform"
    result = _advance(case, folder, model, 0.0, 0, False, observers, start, starts=starts)
    found_first = result.found
    asked = case.cells
    case, result = _refined(case, folder, model, result, observers, log, finer)
    if case.diagnose and result.status in NO_ANSWER:
        result = _diagnosed(case, folder, result, observers, log, asked)
    _from_start(case, result)
    result.summary["cells_asked"] = asked
    result.found_first = found_first or (result.found and result.model is model)
    _finish(folder, result, log, wall0)
    return result


def _refined(case, folder, model, result, observers, log, finer=None):
    """(case, result) after the refinement policy: the same when it does not refine,
    else the finer mesh's (its cells in the case, its files written)."""
    if not (policy(case.refine, model.geometry, case.steady) == "auto" and wants_refinement(result)):
        return case, result
    study = {} if finer is None else {"finer": finer, "ptc_max_cells": PTC_MAX_CELLS}
    refined, fine, levels = refine(model, result, tol=case.newton_tol, **study)
    if fine is not model:  # the run's files and facts from the finer state (already solved)
        log(f"refine: {mesh_in_words(model)} -> {mesh_in_words(fine)} ({', '.join(levels[0]['failed_checks'])} failed)")
        case = replace(case, cells=fine.cells)
        folder.drop_checkpoints()  # the coarse run's are not this case's
        result = _advance(case, folder, fine, 0.0, 0, False, observers, "solved")
        folder.write_case(case.to_dict())  # resume goes on from it
    result.message = result.summary["message"] = refined.message
    result.summary["refinements"] = levels
    return case, result


def _diagnosed(case, folder, result, observers, log, asked):
    """A run without an answer, probed (dolfinx_halo.driver.probe): a steady search
    whose probe settles goes on from the state it reached (the answer, when Newton
    certifies it); otherwise the result carries the diagnosis (summary.json's
    'diagnosis'). The probe's cells come from the ``asked`` ones, not refinement's."""
    model = result.model
    what, found = march_diagnosis(model, case.params, case.steady, case.T, case.newton_tol) if case.from_start \
        else (None, None)
    if what == "diagnosis":
        result.diagnosis = result.summary["diagnosis"] = found
        return result
    if what == "settled":  # Newton from the march's settled profile certified a state on the run's mesh
        again = _advance(case, folder, model, 0.0, 0, False, observers, "solved")
        case, again = _refined(case, folder, model, again, observers, log)
        settled = found["kind"] == "settles"
        got = f"settles by T = {found['t_settled']:.3g}" if settled else f"is at T = {found['ladder'][0]['t_end']:.3g}"
        again.message = again.summary["message"] = (
            f"{result.message}; then the uniform start, marched along its characteristics, {got}, and Newton "
            f"from its profile: {again.message}")
        if again.status not in NO_ANSWER:
            log(f"march: the uniform start {got}; the answer is Newton's from its profile")
            again.summary["found_by_march"], again.start_fate = True, found if settled else None
            return again
        result = again
    if policy_for(model.geometry).probe_cells(model.geometry, asked) is None:
        result.diagnosis = result.summary["diagnosis"] = {
            "kind": "not_probed", "reason": f"no probe on the {model.geometry.name}'s 3D mesh (its time loop "
                                            f"costs minutes): run the radial reduction for why"}
        return result
    diagnosis = diagnose(model.geometry, case.params, asked, model.comm, T=case.T, transient=not case.steady)
    if found is not None:  # what the march said first (no answer from it)
        diagnosis["march"] = {"kind": found["kind"], "reason": found.get("reason", "")}
    probe = diagnosis.pop("model", None)
    if probe is not None and case.steady:
        solved = rescue(model, probe, case.newton_tol)
        if solved is not None:
            if solved is not model:  # the answer is on the probe's uniform mesh
                case = replace(case, cells=solved.cells, mesh=solved.geometry.mesh_kind)
                folder.drop_checkpoints()
                folder.write_case(case.to_dict())
            again = _advance(case, folder, solved, 0.0, 0, False, observers, "solved")
            case, again = _refined(case, folder, solved, again, observers, log)  # a state the cells do not resolve
            same = again.status in NO_ANSWER and again.failed_checks and again.failed_checks == result.failed_checks
            tail = (f"Newton from it ends the same (failed checks: {', '.join(again.failed_checks)})" if same
                    else f"Newton from it: {again.message}")
            again.message = again.summary["message"] = f"{result.message}; then {diagnosis_in_words(diagnosis)}, and {tail}"
            if again.status not in NO_ANSWER:
                log(f"probe: {diagnosis_in_words(diagnosis)}; the answer is Newton's from it")
                again.summary["found_by_probe"] = diagnosis
                return again
            result = again
        diagnosis = {**diagnosis, "kind": "solver_failure",
                     "reason": f"the time loop settles (a steady state exists), but Newton from it "
                               f"{'is not certified: ' + ', '.join(result.failed_checks) if solved else 'fails'}"}
    result.diagnosis = result.summary["diagnosis"] = diagnosis
    return result


def _from_start(case, result):
    """summary.json's reached_from_start (dolfinx_halo.driver.start): a steady answer
    the uniform start does not reach is no answer (the check 'reached_from_start'
    fails; a collapse becomes the run's diagnosis)."""
    summary = result.summary
    if not case.steady or result.status != "steady" or not case.from_start:
        why = ("a time-accurate run: its own march is the start's" if not case.steady else
               "no steady answer" if result.status != "steady" else "not asked (the case's from_start is off)")
        summary.update(reached_from_start=None, from_start=None, from_start_reason=why)
        return
    facts = check_start(result.model.geometry, case.params, result.profile, summary["centre"], result.model.comm,
                        fate=result.start_fate)
    summary.update(reached_from_start=facts["reached_from_start"], from_start=facts.get("from_start"),
                   from_start_reason=facts.get("reason"))
    if facts["reached_from_start"] is False:
        result.checks["reached_from_start"] = {"value": False, "limit": True, "ok": False,
                                               "fix": "none: the dynamics from the uniform start go elsewhere"}
        result.status = "unresolved"
        result.add_message(f"not the state the uniform start reaches: {start_in_words(facts)}")
        fate = facts["from_start"]  # the run's diagnosis: what the start does instead
        result.diagnosis = {"method": "characteristics", **fate, "reason": facts.get("reason", "")}
        summary.update(result.facts(), diagnosis=result.diagnosis)


def resume(out, comm=MPI.COMM_WORLD, T=None, observers=(), log=print) -> Result:
    """Continue the run in ``out`` from its newest readable checkpoint (on any
    number of ranks), to its own end time or to ``T``, with the step size in
    use when the checkpoint was written; returns the new Result. Raises
    FolderError (a usage error) when case.json is incomplete or mistyped, the
    checkpoint belongs to another case, ``T`` is not beyond the checkpoint, or
    the run is finished."""
    wall0 = time.perf_counter()
    folder = RunFolder(out, comm)
    case = read_case(folder.join("case.json"))
    finished = folder.finished()
    try:
        case = case if T is None else replace(case, T=T, steady=False)  # validated
    except ValueError as err:
        raise FolderError(f"{out}/case.json: {err}") from None
    path = folder.latest_checkpoint(log)
    if path is None:
        raise FolderError(f"{out} has no readable checkpoint in {out}/checkpoints: nothing to resume from")
    model = case.model(comm)
    stored = comm.bcast(checkpoint_identity(path) if comm.rank == 0 else None, root=0)
    if stored is not None and stored != identity(model):
        differ = ", ".join(k for k in stored if stored[k] != identity(model).get(k))
        raise FolderError(f"{path} does not belong to the case in {out}/case.json ({differ} differ): "
                          f"the folder mixes two runs")
    t0, step0, dt = read_checkpoint(model, path)
    if finished and (T is None or T <= finished[1]):
        raise FolderError(f"the run in {out} is finished ({finished[0]} at T = {finished[1]:g}): nothing to "
                          f"resume; give --T beyond {max(finished[1], t0):g} to go on")
    if case.T is not None and not case.T > t0 * (1 + 1e-12):
        if T is not None or case.T < t0 * (1 - 1e-12):
            raise FolderError(f"--T {case.T:g} is not beyond the checkpoint's T = {t0:g}")
        log(f"resume: the run reached T = {t0:g} but was stopped before its summary: writing it")
    # V is the checkpoint's: the state's own (recomputing it from A and e would differ from the
    # uninterrupted run's at a checkpoint written at the end, by the lag of the coupling)
    log(f"resuming {out} from {os.path.basename(path)}: T = {t0:g}, step {step0}"
        + (f", dT = {dt:.4g}" if dt > 0 else ""))
    folder.write_case(case.to_dict())
    result = _advance(case, folder, model, t0, step0, True, observers, "current", dt if dt > 0 else None)
    _from_start(case, result)
    _finish(folder, result, log, wall0)
    return result


def _advance(case, folder, model, t0, step0, append, observers, start, dt=None, starts=None):
    """Run the case's strategy on ``model`` with the run's observers (the folder's field
    series and checkpoints, progress); the Result with its summary and profile."""
    strategy = case.strategy_for(model, start, dt, starts)
    # a steady search writes only its answer unless frames of the search are asked for (a
    # resumed one writes it anew); a time-accurate run 20 frames over T by default
    answer_only = case.steady and (not strategy.time_series or case.output_interval is None)
    interval = None if answer_only else (case.output_interval or case.T / 20)
    files = folder.writers(model, interval, t0, first=answer_only or not append, initial=not answer_only,
                           checkpoint_interval=case.checkpoint_interval)
    said = [Progress(model.comm, strategy.name, case.T)] if progress_verbosity() > 0 else []
    result = strategy.run(model, [*files, *observers, *said], t0, step0)
    result.profile = profile_columns(model)
    result.summary = summarize(model, case, result, getattr(strategy, "dt", None), result.profile)
    result.model, result.case = model, case
    centre = result.summary["centre"]
    if files and centre["singular"]:  # ParaView shows where the profile is not resolved
        files[0].annotate({
            "unresolved_core": f"r < {centre['resolved_to']:.3g}: A is singular at the centre, "
                               f"{centre_power_law(centre, 4)}; no value there is a number of the model"})
    return result


def _finish(folder, result, log, wall0):
    """summary.json and profile.csv of a finished run, and a line when it is not an answer."""
    result.summary["wall_s"] = time.perf_counter() - wall0
    folder.finish(result.profile, result.summary)
    line = failure_line(result)
    if line and folder.comm.rank == 0:
        log(line)
