"""The command line's entry point: parse, validate, claim the folder, run the command, and
its errors as exit statuses (see the package's docstring)."""


import os
import sys
import traceback

from mpi4py import MPI

from ..compat import quiet_jit_logging
from ..io import progress, signals
from ..io.files import disk_full, unwritten_file
from ..io.runfolder import FolderError, claim, release, scene_folder
from ..solvers import SolverError, apply_petsc_args
from .options import UsageError
from .parser import build_parser, command_of


def main(argv=None) -> int:
    """Parse, validate (exit 2 before any folder is claimed), claim the command's
    folder, run the command; its exit status."""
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
        command = command_of(args.command)
        prepared = command.prepare(args, comm)
        folder = _claim_folder(command, args, comm, log)
    except (UsageError, ValueError) as err:
        if comm.rank == 0:
            print(f"{parser.prog}: error: {err}", file=sys.stderr)
        return 2
    try:
        return _call(command, args, prepared, comm, log, parser)
    finally:
        if folder:
            release(folder, comm)


def _claim_folder(command, args, comm, log):
    """The folder the command writes, claimed (dolfinx_halo.io.runfolder), or None."""
    if command.folder is None:
        return None
    if command.folder == "resume":
        claim(args.dir, comm, resume=True, log=log)
        return args.dir
    overwrite = args.overwrite
    if command.folder == "scene":
        overwrite = overwrite or args.out is None  # a scene's default folder is its own
        args.out = args.out or scene_folder(args.command)
    claim(args.out, comm, overwrite=overwrite, log=log)
    return args.out


def _call(command, args, prepared, comm, log, parser):
    """The command's call, its errors as exit statuses (see the module docstring)."""
    try:
        return command.call(args, prepared, comm, log)
    except SolverError as err:  # collective: every rank's solve failed alike
        if comm.rank == 0:
            print(f"{parser.prog}: no solution: {err}", file=sys.stderr)
        return 3
    except FolderError as err:  # found once the folder is read (resume): a usage error
        if comm.rank == 0:
            print(f"{parser.prog}: error: {err}", file=sys.stderr)
        return 2
    except signals.Stopped as stop:
        _stopped(stop, getattr(args, "out", None) or getattr(args, "dir", None), comm, parser)
        return 128 + stop.signum
    except OSError as err:
        if not disk_full(err):
            return _traceback_and_abort(comm)
        _disk_full(err, getattr(args, "out", None) or getattr(args, "dir", None), parser)
        if comm.size > 1:  # (the rank that could not write: the others may be waiting in a collective)
            comm.Abort(4)
        return 4
    except Exception:  # one rank failing must not leave the others waiting
        return _traceback_and_abort(comm)


def _traceback_and_abort(comm) -> int:
    """The traceback of the exception being handled; on several ranks, abort them all (exit 1)."""
    traceback.print_exc()
    sys.stderr.flush()
    if comm.size > 1:
        comm.Abort(1)
    return 1


def _disk_full(err, where, parser):
    """The one line of a run whose disk filled: which file, what is kept, how to go on."""
    from ..io.checkpoint import latest_checkpoint

    kept = latest_checkpoint(os.path.join(where, "checkpoints")) if where else None
    print(f"{parser.prog}: the disk is full: {unwritten_file(err) or 'a file'} could not be written"
          + (f"; the checkpoints before it are kept (the newest: {os.path.basename(kept)}): free space and "
             f"continue with `python -m dolfinx_halo resume {where}`" if kept else
             "; no checkpoint was written before it: free space and run it again"), file=sys.stderr, flush=True)


def _stopped(stop, where, comm, parser):
    """The line of a run stopped by a signal (and, stopped at once on several ranks, the abort)."""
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
