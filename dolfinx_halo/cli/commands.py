"""The command line as a table: one :class:`Command` a command (its arguments,
what is validated before any folder is claimed, the folder it writes, and the
call into the API, which returns the exit status). Scenes are commands made by
:func:`scene_command`; a scene is imported only when it is run (or listed)."""

import argparse
from dataclasses import dataclass
from typing import Callable

from .. import scenes
from ..geometry import GEOMETRIES, RADIAL
from ..io import progress
from ..io.files import json_line
from ..io.runfolder import scene_folder
from ..report import run_in_words
from ..driver.result import NO_ANSWER
from ..simulation import resume, run
from . import fitting
from .arguments import boundaries_setup, case_from_args, discretisation_overrides, parameter_settings
from .options import (add_discretisation_options, add_model_options, add_output_folder, add_verbosity,
                      non_negative_int, positive_int)

@dataclass(frozen=True)
class Command:
    """``arguments(parser)`` adds the options; ``prepare(args, comm)`` validates
    them before any folder is claimed (raising UsageError or ValueError: exit 2)
    and returns what ``call(args, prepared, comm, log)`` needs; ``call`` returns
    the exit status. ``folder``: 'out' (--out, claimed), 'scene' (--out, default
    results/NAME), 'resume' (the run folder DIR) or None."""

    name: str
    help: str
    description: str | None
    arguments: Callable
    call: Callable
    prepare: Callable = lambda args, comm: None
    folder: str | None = "out"


def report(summary, words, log) -> int:
    """The facts of a run's summary as one JSON line, its sentence, and the exit status."""
    summary = summary or {}
    facts = {k: summary[k] for k in ("geometry", "cells", "ranks", "solver", "status", "failed_checks", "steps",
                                     "newton_iterations", "t_end", "steady", "residual", "peak_r", "peak_A",
                                     "wall_s") if k in summary}
    stab = summary.get("stability") or {}
    if stab.get("computed"):
        facts["stable"], facts["max_growth_rate"] = stab["stable"], stab["max_real"]
    if facts:
        log(json_line(facts))
    if progress.verbosity() > 0:
        sentence = words(summary)
        if sentence:
            log(sentence)
    return 3 if summary.get("status") in NO_ANSWER else 0


# --- solve and resume: one run

def _solve_arguments(p):
    p.add_argument("--config", metavar="FILE", default=None,
                   help="read the case from FILE (TOML, or the case.json a run wrote); options given here override it")
    p.add_argument("--geometry", choices=list(GEOMETRIES), default=None,
                   help="; ".join(f"{g.name}: {g.description}" for g in GEOMETRIES.values()))
    add_model_options(p)
    add_discretisation_options(p, required=False)
    when = p.add_mutually_exclusive_group()
    when.add_argument("--T", type=float, help="run to this time")
    when.add_argument("--steady", action="store_true", help="run until steady (see --tol, --T-max)")
    add_output_folder(p)


def _solve(args, case, comm, log):
    return report(run(case, args.out, comm=comm, log=log).summary, lambda s: run_in_words(s, args.out), log)


def _resume_arguments(p):
    p.add_argument("dir", metavar="DIR")
    p.add_argument("--T", type=float, default=None, help="run to this time instead of the run's own end")
    add_verbosity(p)


def _resume(args, _, comm, log):
    return report(resume(args.dir, comm=comm, T=args.T, log=log).summary, lambda s: run_in_words(s, args.dir), log)


# --- the studies

def _stress_arguments(p):
    p.add_argument("--points", type=positive_int, default=500, help="number of cases (default 500)")
    p.add_argument("--seed", type=non_negative_int, default=0, help="random seed (default 0)")
    p.add_argument("--quick", action="store_true", help="40 cases on coarser meshes")
    p.add_argument("--box", choices=("cli", "paper"), default="cli",
                   help="the parameter box: the one the CLI documents (default), or the paper's own "
                        "(alpha <= 1, M <= 10, Gamma and V0 in 0.1-10)")
    add_output_folder(p)


def _stress(args, _, comm, log):
    from ..studies.stress import run_stress

    result = run_stress(args.out, args.points, args.seed, args.quick, comm=comm, log=log, box=args.box)
    return 3 if result["silent_failures"] else 0


def _bench_arguments(p):
    p.add_argument("--quick", action="store_true", help="20-80 cells, the merge at 16 cells only (~20 s)")
    add_output_folder(p)


def _bench(args, _, comm, log):
    from ..studies.bench import run_bench

    run_bench(args.out, args.quick, comm=comm, log=log)
    return 0


def _boundaries_arguments(p):
    p.add_argument("--geometry", choices=RADIAL, default="sphere",
                   help="a radial geometry (default sphere)")
    add_model_options(p)
    p.add_argument("--cells", type=positive_int, default=200, help="radial cells (default 200; graded mesh)")
    p.add_argument("--grid", type=positive_int, default=8, help="points per axis of the coarse map (default 8)")
    p.add_argument("--Gamma-range", type=float, nargs=2, default=(0.1, 10.0), metavar=("LO", "HI"),
                   help="the box in Gamma (default 0.1 10)")
    p.add_argument("--V0-range", type=float, nargs=2, default=(0.03, 10.0), metavar=("LO", "HI"),
                   help="the box in V0 (default 0.03 10)")
    p.add_argument("--convergence", type=non_negative_int, default=None, metavar="CELLS",
                   help="locate every point again on CELLS cells and report how far it moves (default twice "
                        "--cells; 0: not checked, and the curves are then reported without their convergence)")
    add_output_folder(p)


def _boundaries(args, setup, comm, log):
    from ..studies.boundaries import run_boundaries

    geometry, base, box = setup
    result, _ = run_boundaries(geometry, args.cells, base, args.out, box=box, n=args.grid,
                               finer=2 * args.cells if args.convergence is None else args.convergence,
                               comm=comm, log=log)
    return 0 if result["points"] else 3


def _list(args, _, comm, log):
    for name, module in scenes.available().items():
        log(f"{name:16s} {scenes.describe(module)}")
    return 0


# --- scenes

def _scene_arguments(name):
    def arguments(p) -> None:
        add_output_folder(p, default=scene_folder(name))
        p.add_argument("--quick", action="store_true", help="coarse and fast")
        p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                       help="a model parameter of the scene (alpha, Gamma, V0, M, B, nu, eta, eta_prime, e_b, "
                            "relaxation); repeat for more. A scene that varies a parameter keeps its own values")
        p.add_argument("--geometry", choices=list(GEOMETRIES), default=None,
                       help="run the scene on another geometry (e.g. demo_merge --geometry square: the whole "
                            "square instead of its symmetric quarter)")
        add_discretisation_options(p, required=False)
    return arguments


def _scene_prepare(args, comm):
    settings = parameter_settings(args.set)
    scenes.scene_case(scenes.load(args.command), args.quick, params=settings, **discretisation_overrides(args))
    return settings


def _scene(args, settings, comm, log):
    summary = scenes.run_scene(args.command, args.out, quick=args.quick, comm=comm, log=log, params=settings,
                               **discretisation_overrides(args))
    return report(summary, lambda s: scenes.scene_in_words(args.command, s, args.out), log)


def scene_command(name, describe=False) -> Command:
    """The command of scene ``name`` (its module is imported for its description only when ``describe``)."""
    return Command(name, f"scene ({name}; see list)", scenes.load(name).__doc__ if describe else f"scene {name}",
                   _scene_arguments(name), _scene, _scene_prepare, "scene")


COMMANDS = (
    Command("solve", "run one case and write summary.json, profile.csv, fields.xdmf",
            "Run one case. Writes DIR/summary.json, DIR/profile.csv (radial geometries) and DIR/fields.xdmf "
            "(+ .h5) with A, e, V over time.",
            _solve_arguments, _solve, lambda args, comm: case_from_args(args, comm.size)),
    Command("resume", "continue a run from its newest checkpoint",
            "Continue the run in DIR from DIR/checkpoints (on any number of ranks), writing a new segment of its "
            "field series (fields_partN.xdmf) and its summary and profile.",
            _resume_arguments, _resume, folder="resume"),
    Command("stress", "the numerical stability stress suite (random cases, judged)",
            "Random cases from the documented parameter box (steady radial, fixed-step radial, steady 2D square), "
            "dealt to the MPI ranks; an independent judge recomputes positivity and the balances from the written "
            "files and counts silent failures. Writes DIR/stress.csv and DIR/summary.json.",
            _stress_arguments, _stress),
    Command("bench", "run time against error (steady solvers, time integrators)",
            "Work-precision: the alpha = 0 closed form (strip, cylinder, sphere) and the sphere halo against a "
            "self-converged reference (Newton P1 / P2, pseudo-time, PETSc LU / MUMPS), and demo_merge's merge time "
            "against its dT -> 0 extrapolation (BDF2 over the step and rtol, backward Euler over dT) and over h. "
            "Writes DIR/bench.csv, DIR/summary.json (with the time to reach 1e-3, 1e-4, 1e-5) and DIR/bench.png. "
            "The merge runs on every rank.",
            _bench_arguments, _bench),
    Command("boundaries", "phase boundaries in (Gamma, V0) traced by pseudo-arclength continuation",
            "The boundaries between the classes of steady states (the maximum of A at the centre, on a shell, at "
            "the edge) in the (Gamma, V0) box, each traced as a curve by pseudo-arclength continuation of the "
            "steady equations plus the boundary's test function = 0, every point confirmed by two Newton solves "
            "across it. Writes DIR/boundaries.csv, DIR/summary.json and DIR/boundaries.png (the curves over a "
            "coarse class map).",
            _boundaries_arguments, _boundaries, lambda args, comm: boundaries_setup(args)),
    Command("fit", "fit parameters to measured radial profiles, with standard errors and verdicts",
            "Least squares of one or more droplets' radial profiles (an intensity proportional to A, one unknown "
            "scale per droplet) over the steady states of a radial reduction: Newton steady states with exact "
            "sensitivities, trust-region search from the cheapest points of a coarse grid, the covariance from the "
            "Gauss-Newton Hessian and which parameter combinations the data do not determine. Writes DIR/fit.json, "
            "DIR/fit.png, DIR/fitted.csv and DIR/case.json (the fitted case: solve --config DIR/case.json).",
            fitting.arguments, fitting.call, fitting.prepare),
    Command("list", "list the scenes (demos)", "List the scenes.", lambda p: None, _list, folder=None),
)

#: the formatter of a scene's description (its module docstring, as written)
SCENE_FORMAT = argparse.RawDescriptionHelpFormatter
