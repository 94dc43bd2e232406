"""Command line: ``python -m dolfinx_halo {solve, resume, list, demo_NAME} ...``.

PETSc options go after ``--``, e.g. ``... -- -halo_V_ksp_monitor``; every
solver has its own prefix (see dolfinx_halo.solvers). Scenes are imported
only when one is run (or listed), not to build the parser.

Exit status: 0 steady / completed (every check passed), 3 not steady,
unresolved (a check failed), diverged, or a solver that gave no solution
(e.g. a direct solve whose residual is wrong), 2 bad usage, 1 internal
error, 128 + N when stopped by signal N (Ctrl-C: 130; mpirun passes it on
as SIGTERM: 143), with one line saying so: a run that checkpoints writes a
checkpoint after the step in progress first (dolfinx_halo.signals), and says
how to resume it. One run per folder: dolfinx_halo.runfolder.
"""

import argparse
import os
import sys
import traceback

from mpi4py import MPI

from . import __version__, progress, scenes, signals
from .compat import DOLFINX_VERSION, quiet_jit_logging
from .meshes import GEOMETRIES
from .parameters import RELAXATION_LAWS, Parameters
from .simulation import CFL_STEADY, CFL_TRANSIENT, STEADY_SOLVERS, Case, resume, run_case
from .output import json_line
from .refinement import REFINE_POLICIES
from .runfolder import FolderError, claim, release
from .solvers import SolverError, apply_petsc_args

#: statuses that are not an answer: exit status 3
NO_ANSWER = ("not_steady", "diverged", "unresolved")


class UsageError(Exception):
    pass


class Parser(argparse.ArgumentParser):
    """Bad arguments: one line on stderr, exit status 2."""

    def error(self, message):
        raise UsageError(message)


def non_negative_int(s):
    v = int(s)
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be a non-negative integer, got {s}")
    return v


def positive_int(s):
    v = int(s)
    if v <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {s}")
    return v


#: model options of `solve`: (Parameters field, option, help); their default is Parameters'
MODEL_OPTIONS = (("alpha", "--alpha", "elastic / viscous stress"),
                 ("Gamma", "--Gamma", "disassembly / strain relaxation rate"),
                 ("V0", "--V0", "polymerisation speed at the boundary, > 0"),
                 ("M", "--M", "myosin contractility"),
                 ("B", "--B", "bulk assembly rate"),
                 ("nu", "--nu", "elastic modulus exponent, G ~ A^nu"),
                 ("eta", "--eta", "shear viscosity / (2 eta + eta')"),
                 ("eta_prime", "--eta-prime", "second viscosity / (2 eta + eta') (-1: the paper's 2D eta' = -eta)"),
                 ("e_b", "--e-b", "strain of new network at the boundary"))


def _add_model_options(p):
    g = p.add_argument_group("model parameters (nondimensional; default: --config's, else the value shown)")
    d = Parameters()
    for name, option, words in MODEL_OPTIONS:
        g.add_argument(option, type=float, default=None, help=f"{words} (default {getattr(d, name)})")
    g.add_argument("--relaxation", choices=RELAXATION_LAWS, default=None,
                   help="strain relaxation law: linear (1-e) or quadratic (1-e)|1-e| (default linear)")


def _add_discretisation_options(p, required=True):
    g = p.add_argument_group("discretisation and time stepping")
    g.add_argument("--cells", type=positive_int, default=None,
                   help="cells across the unit radius" + ("" if required else " (a scene: its own)"))
    g.add_argument("--degree", type=positive_int, default=None, help="Lagrange degree of A and e (default 1)")
    g.add_argument("--vdegree", type=positive_int, default=None,
                   help="Lagrange degree of V (default degree + 1)")
    g.add_argument("--dt", type=float, default=None, help="time step (default cfl * h / V0)")
    g.add_argument("--rtol", type=float, default=None,
                   help="--T runs: second-order adaptive time steps (BDF2, V coupled within the step) to this "
                        "relative local error (e.g. 1e-3); default: backward-Euler steps of --dt")
    g.add_argument("--cfl", type=float, default=None,
                   help=f"Courant number of the default step (default {CFL_TRANSIENT:g}; {CFL_STEADY:g} with --steady)")
    g.add_argument("--solver", choices=STEADY_SOLVERS, default=None,
                   help="how a steady state is found: newton (SNES on the steady equations, globalised by "
                        "pseudo-transient continuation, with linear stability; the default, except on the 3D "
                        "ball) or pseudo-time (the certified time loop)")
    g.add_argument("--newton-tol", type=float, default=None,
                   help="newton: steady when |F| / |F(uniform state)| is below this (default 1e-10)")
    g.add_argument("--no-stability", action="store_true", help="newton: skip the eigenvalues of the steady state")
    g.add_argument("--refine", choices=REFINE_POLICIES, default=None,
                   help="auto: when a steady state fails a resolution check (positivity, balances, boundary "
                        "layer, oscillation), solve again with twice the cells, up to a cap; off: report it "
                        "'unresolved' (default: auto for steady radial runs, off otherwise)")
    g.add_argument("--tol", type=float, default=None,
                   help="pseudo-time: steady when the mean |dA/dT| and |de/dT| are below this (default 1e-6)")
    g.add_argument("--T-max", type=float, default=None, help="give up on a steady state at this time (default 200)")
    g.add_argument("--max-steps", type=positive_int, default=None,
                   help="give up on a steady state after this many steps (default: no limit)")
    g.add_argument("--output-interval", type=float, default=None,
                   help="time between XDMF frames (default T/20; a steady run writes only its answer unless "
                        "given, for the pseudo-time search)")
    g.add_argument("--checkpoint-interval", type=float, default=None,
                   help="time between checkpoints in DIR/checkpoints (default: at the end only)")


def _add_verbosity(p):
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines and no closing sentence")
    p.add_argument("-v", "--verbose", action="store_true", help="a progress line after every step")


def _add_output_folder(p, default=None):
    """--out DIR (required unless a scene's ``default``, which is its own and cleared when
    re-run) and --overwrite (dolfinx_halo.runfolder: one run per folder)."""
    words = f"default {default}, cleared first when it is re-run" if default else "one run per folder"
    p.add_argument("--out", required=default is None, default=None, metavar="DIR", help=f"output folder ({words})")
    p.add_argument("--overwrite", action="store_true", help="clear DIR first if it holds another run")
    _add_verbosity(p)


def build_parser(argv=None):
    parser = Parser(prog="python -m dolfinx_halo",
                    description="F-actin halos in droplets: a compressible, viscoelastic, assembling and "
                                "disassembling network (FEniCSx). PETSc options go after '--'.")
    parser.add_argument("--version", action="version",
                        version=f"dolfinx_halo {__version__} (dolfinx {DOLFINX_VERSION})")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)

    solve = sub.add_parser("solve", help="run one case and write summary.json, profile.csv, fields.xdmf",
                           description="Run one case. Writes DIR/summary.json, DIR/profile.csv (radial "
                                       "geometries) and DIR/fields.xdmf (+ .h5) with A, e, V over time.")
    solve.add_argument("--config", metavar="FILE", default=None,
                       help="read the case from FILE (TOML, or the case.json a run wrote); options given "
                            "here override it")
    solve.add_argument("--geometry", choices=list(GEOMETRIES), default=None,
                       help="; ".join(f"{g.name}: {g.description}" for g in GEOMETRIES.values()))
    _add_model_options(solve)
    _add_discretisation_options(solve, required=False)
    when = solve.add_mutually_exclusive_group()
    when.add_argument("--T", type=float, help="run to this time")
    when.add_argument("--steady", action="store_true", help="run until steady (see --tol, --T-max)")
    _add_output_folder(solve)

    res = sub.add_parser("resume", help="continue a run from its newest checkpoint",
                         description="Continue the run in DIR from DIR/checkpoints (on any number of ranks), "
                                     "writing a new segment of its field series (fields_partN.xdmf) and its summary and "
                                     "profile.")
    res.add_argument("dir", metavar="DIR")
    res.add_argument("--T", type=float, default=None, help="run to this time instead of the run's own end")
    _add_verbosity(res)

    stress = sub.add_parser("stress", help="the numerical stability stress suite (random cases, judged)",
                            description="Random cases from the documented parameter box (steady radial, "
                                        "fixed-step radial, steady 2D square), dealt to the MPI ranks; an "
                                        "independent judge recomputes positivity and the balances from the "
                                        "written files and counts silent failures. Writes DIR/stress.csv and "
                                        "DIR/summary.json.")
    stress.add_argument("--points", type=positive_int, default=500, help="number of cases (default 500)")
    stress.add_argument("--seed", type=non_negative_int, default=0, help="random seed (default 0)")
    stress.add_argument("--quick", action="store_true", help="40 cases on coarser meshes")
    _add_output_folder(stress)

    bench = sub.add_parser("bench", help="run time against error (steady solvers, time integrators)",
                           description="Work-precision: the alpha = 0 closed form (strip, cylinder, sphere) and the "
                                       "sphere halo against a self-converged reference (Newton P1 / P2, pseudo-time, "
                                       "PETSc LU / MUMPS), and demo_merge's merge time against its dT -> 0 "
                                       "extrapolation (BDF2 over the step and rtol, backward Euler over dT) and over "
                                       "h. Writes DIR/bench.csv, DIR/summary.json (with the time to reach 1e-3, "
                                       "1e-4, 1e-5) and DIR/bench.png. The merge runs on every rank.")
    bench.add_argument("--quick", action="store_true", help="20-80 cells, the merge at 16 cells only (~20 s)")
    _add_output_folder(bench)
    sub.add_parser("list", help="list the scenes (demos)", description="List the scenes.")
    wanted = set(argv or ())
    commands = {"solve", "resume", "stress", "bench", "list"}
    if argv and argv[0] in commands and not wanted & {"-h", "--help"}:
        return parser  # a command that is not a scene: no scene parsers to build (15 ms)
    for name in scenes.names():
        # only the scene asked for is imported, for its description
        doc = scenes.load(name).__doc__ if name in wanted else f"scene {name}"
        demo = sub.add_parser(name, help=f"scene ({name}; see list)", description=doc,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
        _add_output_folder(demo, default=f"results/{name}")
        demo.add_argument("--quick", action="store_true", help="coarse and fast")
        demo.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                          help="a model parameter of the scene (alpha, Gamma, V0, M, B, nu, eta, eta_prime, e_b, "
                               "relaxation); repeat for more. A scene that varies a parameter keeps its own values")
        _add_discretisation_options(demo, required=False)
    return parser


#: Case fields that `solve` options set directly (option dest == field)
CASE_OPTIONS = ("cells", "degree", "vdegree", "dt", "rtol", "cfl", "solver", "newton_tol", "tol", "T_max",
                "max_steps", "output_interval", "checkpoint_interval", "refine")


def _case_from_args(args):
    """The Case of `solve`: --config's (or the defaults), then every option given."""
    from dataclasses import replace

    from .simulation import case_from_file

    case = case_from_file(args.config) if args.config else Case(geometry=None)
    changes = {name: getattr(args, name) for name, *_ in MODEL_OPTIONS if getattr(args, name) is not None}
    if args.relaxation is not None:
        changes["relaxation"] = args.relaxation
    case = replace(case, params=replace(case.params, **changes))
    for name in CASE_OPTIONS:
        if getattr(args, name) is not None:
            setattr(case, name, getattr(args, name))
    if args.geometry is not None:
        case.geometry = args.geometry
    if args.no_stability:
        case.stability = False
    if args.T is not None:
        case.T, case.steady = args.T, False
    elif args.steady:
        case.T, case.steady = None, True
    if case.geometry is None:
        raise UsageError("--geometry is required (or a --config that names one)")
    if case.T is None and not case.steady:
        raise UsageError("one of --T or --steady is required (or a --config that gives one)")
    return case.validate()


def _discretisation_overrides(args):
    overrides = {k: getattr(args, k) for k in CASE_OPTIONS}
    if args.no_stability:
        overrides["stability"] = False
    return overrides


def _parameter_settings(pairs):
    """{name: value} of --set NAME=VALUE (UsageError for an unknown name or a bad value)."""
    from dataclasses import fields

    names = {f.name: f.type for f in fields(Parameters)}
    settings = {}
    for pair in pairs:
        name, sep, value = pair.partition("=")
        name = name.strip().replace("-", "_")
        if not sep or name not in names:
            raise UsageError(f"--set {pair}: give NAME=VALUE with NAME one of {', '.join(names)}")
        if name == "relaxation":
            settings[name] = value.strip()
            continue
        try:
            settings[name] = float(value)
        except ValueError:
            raise UsageError(f"--set {pair}: {value!r} is not a number") from None
    return settings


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
        case = _case_from_args(args) if args.command == "solve" else None
        settings = _parameter_settings(args.set) if hasattr(args, "set") else {}
        if args.command in scenes.names():
            scenes.scene_case(scenes.load(args.command), args.quick, params=settings,
                              **_discretisation_overrides(args))  # validated before the folder is claimed
        if case is not None and case.geometry_object().radial and comm.size > case.cells:
            raise UsageError(f"{case.cells} radial cells cannot be shared by {comm.size} ranks: use more --cells "
                             f"or fewer ranks")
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
    """The folder this command writes, claimed (dolfinx_halo.runfolder), or None."""
    if args.command in ("solve", "stress", "bench"):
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
            from .bench import run_bench

            run_bench(args.out, args.quick, comm=comm, log=log)
            return 0
        if args.command == "stress":
            from .stress import run_stress

            result = run_stress(args.out, args.points, args.seed, args.quick, comm=comm, log=log)
            return 3 if result["silent_failures"] else 0
        if args.command == "solve":
            summary = run_case(case, args.out, comm=comm, log=log)
        elif args.command == "resume":
            summary = resume(args.dir, comm=comm, T=args.T, log=log)
        else:
            summary = scenes.run_scene(args.command, args.out, quick=args.quick, comm=comm, log=log,
                                       params=_parameter_settings(args.set), **_discretisation_overrides(args))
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
                     else progress.in_words(summary, folder))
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
