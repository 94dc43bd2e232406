"""The command line's parser: commands, options and their help. Scenes are
imported only when one is run (or listed), not to build the parser."""

import argparse

from .. import scenes
from ..version import __version__
from ..compat import DOLFINX_VERSION
from ..driver.refinement import REFINE_POLICIES
from ..driver.strategies import STEADY_SOLVERS
from ..driver.strategies.pseudo_time import CFL as CFL_STEADY
from ..driver.strategies.transient import CFL as CFL_TRANSIENT
from ..geometry import GEOMETRIES
from ..parameters import RELAXATION_LAWS, Parameters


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
    g.add_argument("--mesh", choices=("uniform", "graded", "focused"), default=None,
                   help="radial geometries: graded (the default for steady states: cells growing from r = 1e-4, "
                        "the singular centre resolved), uniform ([0, 1] in --cells cells; the default in time) or "
                        "focused ([0, 1], cells growing from 1e-6 * 40 / cells at R = 0: a collapse into the centre)")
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
    g.add_argument("--no-diagnose", action="store_true",
                   help="a run without an answer ends there (default: it is probed for why: a collapse, an "
                        "oscillation, an unstable state, a step too large or a solver failure; a steady search "
                        "whose probe settles goes on from there)")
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
    re-run) and --overwrite (dolfinx_halo.io.runfolder: one run per folder)."""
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
    stress.add_argument("--box", choices=("cli", "paper"), default="cli",
                        help="the parameter box: the one the CLI documents (default), or the paper's own "
                             "(alpha <= 1, M <= 10, Gamma and V0 in 0.1-10)")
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
    bnd = sub.add_parser("boundaries", help="phase boundaries in (Gamma, V0) traced by pseudo-arclength continuation",
                         description="The boundaries between the classes of steady states (the maximum of A at "
                                     "the centre, on a shell, at the edge) in the (Gamma, V0) box, each traced as a "
                                     "curve by pseudo-arclength continuation of the steady equations plus the "
                                     "boundary's test function = 0, every point confirmed by two Newton solves "
                                     "across it. Writes DIR/boundaries.csv, DIR/summary.json and "
                                     "DIR/boundaries.png (the curves over a coarse class map).")
    bnd.add_argument("--geometry", choices=("strip", "cylinder", "sphere"), default="sphere",
                     help="a radial geometry (default sphere)")
    _add_model_options(bnd)
    bnd.add_argument("--cells", type=positive_int, default=200, help="radial cells (default 200; graded mesh)")
    bnd.add_argument("--grid", type=positive_int, default=8, help="points per axis of the coarse map (default 8)")
    bnd.add_argument("--Gamma-range", type=float, nargs=2, default=(0.1, 10.0), metavar=("LO", "HI"),
                     help="the box in Gamma (default 0.1 10)")
    bnd.add_argument("--V0-range", type=float, nargs=2, default=(0.03, 10.0), metavar=("LO", "HI"),
                     help="the box in V0 (default 0.03 10)")
    bnd.add_argument("--convergence", type=non_negative_int, default=None, metavar="CELLS",
                     help="locate every point again on CELLS cells and report how far it moves (default twice "
                          "--cells; 0: not checked, and the curves are then reported without their convergence)")
    _add_output_folder(bnd)
    sub.add_parser("list", help="list the scenes (demos)", description="List the scenes.")
    wanted = set(argv or ())
    commands = {"solve", "resume", "stress", "bench", "list", "boundaries"}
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
        demo.add_argument("--geometry", choices=list(GEOMETRIES), default=None,
                          help="run the scene on another geometry (e.g. demo_merge --geometry square: the whole "
                               "square instead of its symmetric quarter)")
        _add_discretisation_options(demo, required=False)
    return parser
