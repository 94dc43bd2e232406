"""Command line: ``python -m dolfinx_halo {solve, resume, list, stress, bench, boundaries, demo_NAME} ...``.

PETSc options go after ``--``, e.g. ``... -- -halo_V_ksp_monitor``; every
solver has its own prefix (see dolfinx_halo.solvers). Scenes are imported
only when one is run (or listed), not to build the parser.

Exit status: 0 steady / completed (every check passed), 3 not steady,
unresolved (a check failed), diverged, or a solver that gave no solution
(e.g. a direct solve whose residual is wrong), 2 bad usage, 1 internal
error, 128 + N when stopped by signal N (Ctrl-C: 130; mpirun passes it on
as SIGTERM: 143), with one line saying so: a run that checkpoints writes a
checkpoint after the step in progress first (dolfinx_halo.io.signals), and says
how to resume it. One run per folder: dolfinx_halo.io.runfolder.
"""

import os
import sys
import traceback

from mpi4py import MPI

from .. import scenes
from ..compat import quiet_jit_logging
from ..io import progress, signals
from ..io.files import json_line
from ..io.runfolder import FolderError, claim, release
from ..report import in_words
from ..simulation import resume, run
from ..solvers import SolverError, apply_petsc_args
from .arguments import boundaries_setup, case_from_args, discretisation_overrides, parameter_settings
from .parser import UsageError, build_parser

#: statuses that are not an answer: exit status 3
NO_ANSWER = ("not_steady", "diverged", "unresolved")


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    petsc_args = []
    if "--" in argv:
        i = argv.index("--")
        argv, petsc_args = argv[:i], argv[i + 1:]
    comm = MPI.COMM_WORLD
    signals.install()
    quiet_jit_logging()
    log = print if comm.rank == 0 else (lambda *a, **k: None)
    parser = build_parser(argv)
    try:
        args = parser.parse_args(argv)
        if args.command is None:
            raise UsageError("a command is required (solve, list or a demo; see --help)")
        apply_petsc_args(petsc_args)
        quiet, verbose = getattr(args, "quiet", False), getattr(args, "verbose", False)
        progress.configure(0 if quiet else (2 if verbose else 1))
        case = case_from_args(args, comm.size) if args.command == "solve" else None
        if args.command == "boundaries":
            boundaries_setup(args)  # validated before the folder is claimed
        settings = parameter_settings(args.set) if hasattr(args, "set") else {}
        if args.command in scenes.names():
            scenes.scene_case(scenes.load(args.command), args.quick, params=settings,
                              **discretisation_overrides(args))  # validated before the folder is claimed
        folder = _claim_folder(args, comm, log)
    except (UsageError, ValueError) as err:
        if comm.rank == 0:
            print(f"{parser.prog}: error: {err}", file=sys.stderr)
        return 2
    try:
        return _run(args, case, comm, log, parser)
    finally:
        if folder:
            release(folder, comm)


def _claim_folder(args, comm, log):
    """The folder this command writes, claimed (dolfinx_halo.io.runfolder), or None."""
    if args.command in ("solve", "stress", "bench", "boundaries"):
        folder, overwrite = args.out, args.overwrite
    elif args.command == "resume":
        claim(args.dir, comm, resume=True, log=log)
        return args.dir
    elif args.command in scenes.names():
        folder = args.out or os.path.join("results", args.command)
        overwrite = args.overwrite or args.out is None  # a scene's default folder is its own
        args.out = folder
    else:
        return None
    claim(folder, comm, overwrite=overwrite, log=log)
    return folder


def _run(args, case, comm, log, parser):
    try:
        if args.command == "list":
            for name, module in scenes.available().items():
                log(f"{name:16s} {scenes.describe(module)}")
            return 0
        if args.command == "bench":
            from ..studies.bench import run_bench

            run_bench(args.out, args.quick, comm=comm, log=log)
            return 0
        if args.command == "stress":
            from ..studies.stress import run_stress

            result = run_stress(args.out, args.points, args.seed, args.quick, comm=comm, log=log, box=args.box)
            return 3 if result["silent_failures"] else 0
        if args.command == "boundaries":
            from ..studies.boundaries import run_boundaries

            geometry, base, box = boundaries_setup(args)
            result, _ = run_boundaries(geometry, args.cells, base, args.out, box=box, n=args.grid,
                                       finer=2 * args.cells if args.convergence is None else args.convergence,
                                       comm=comm, log=log)
            return 0 if result["points"] else 3
        if args.command == "solve":
            summary = run(case, args.out, comm=comm, log=log).summary
        elif args.command == "resume":
            summary = resume(args.dir, comm=comm, T=args.T, log=log).summary
        else:
            summary = scenes.run_scene(args.command, args.out, quick=args.quick, comm=comm, log=log,
                                       params=parameter_settings(args.set), **discretisation_overrides(args))
        summary = summary or {}
        facts = {k: summary[k] for k in ("geometry", "cells", "ranks", "solver", "status", "failed_checks",
                                         "steps", "newton_iterations", "t_end", "steady", "residual", "peak_r",
                                         "peak_A", "wall_s") if k in summary}
        stab = summary.get("stability") or {}
        if stab.get("computed"):
            facts["stable"], facts["max_growth_rate"] = stab["stable"], stab["max_real"]
        if facts:
            log(json_line(facts))
        if progress.verbosity() > 0:
            folder = getattr(args, "out", None) or getattr(args, "dir", None)
            words = (scenes.in_words(args.command, summary, folder) if args.command in scenes.names()
                     else in_words(summary, folder))
            if words:
                log(words)
        return 3 if summary.get("status") in NO_ANSWER else 0
    except SolverError as err:  # collective: every rank's solve failed alike
        if comm.rank == 0:
            print(f"{parser.prog}: no solution: {err}", file=sys.stderr)
        return 3
    except FolderError as err:  # found once the folder is read (resume): a usage error
        if comm.rank == 0:
            print(f"{parser.prog}: error: {err}", file=sys.stderr)
        return 2
    except signals.Stopped as stop:
        where = getattr(args, "out", None) or getattr(args, "dir", None)
        if comm.rank == 0:
            if stop.checkpoint:
                print(f"{parser.prog}: stopped by {stop}; checkpoint {stop.checkpoint} written: continue "
                      f"with `python -m dolfinx_halo resume {where}`", file=sys.stderr)
            else:
                print(f"{parser.prog}: stopped by {stop} before the run finished"
                      + (f"; the files in {where} are incomplete" if where else ""), file=sys.stderr)
        sys.stderr.flush()
        if comm.size > 1 and not stop.checkpoint:  # stopped at once, maybe on this rank alone
            comm.Abort(128 + stop.signum)
        return 128 + stop.signum
    except Exception:  # one rank failing must not leave the others waiting
        traceback.print_exc()
        sys.stderr.flush()
        if comm.size > 1:
            comm.Abort(1)
        return 1
