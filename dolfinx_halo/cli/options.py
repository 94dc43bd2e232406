"""The command line's options and their help: the parser class (a bad argument
is one line, exit 2), the option groups the commands share."""

import argparse
from typing import NoReturn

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

    def error(self, message) -> NoReturn:
        raise UsageError(message)


def non_negative_int(s) -> int:
    v = int(s)
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be a non-negative integer, got {s}")
    return v


def positive_int(s) -> int:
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


def add_model_options(p) -> None:
    g = p.add_argument_group("model parameters (nondimensional; default: --config's, else the value shown)")
    d = Parameters()
    for name, option, words in MODEL_OPTIONS:
        g.add_argument(option, type=float, default=None, help=f"{words} (default {getattr(d, name)})")
    g.add_argument("--relaxation", choices=RELAXATION_LAWS, default=None,
                   help="strain relaxation law: linear (1-e) or quadratic (1-e)|1-e| (default linear)")


def add_discretisation_options(p, required=True) -> None:
    g = p.add_argument_group("discretisation and time stepping")
    g.add_argument("--cells", type=positive_int, default=None,
                   help="cells per unit length, 1 / h (the unit radius of a droplet, the unit side of the square; "
                        "a graded mesh's largest cell)" + ("" if required else " (a scene: its own)"))
    g.add_argument("--degree", type=positive_int, default=None, help="Lagrange degree of A and e (default 1)")
    g.add_argument("--vdegree", type=positive_int, default=None,
                   help="Lagrange degree of V (default degree + 1; degree on the 3D ball)")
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
    g.add_argument("--no-from-start", action="store_true",
                   help="a radial steady answer is not held against what the uniform start does (default: it "
                        "is marched along its characteristics; a collapse first makes the answer unresolved)")
    g.add_argument("--no-diagnose", action="store_true",
                   help="a run without an answer ends there (default: it is probed for why: a collapse, an "
                        "oscillation, an unstable state, a step too large or a solver failure; a steady search "
                        "whose probe settles goes on from there)")
    g.add_argument("--refine", choices=REFINE_POLICIES, default=None,
                   help="auto: when a steady state fails a resolution check (positivity, balances, boundary "
                        "layer, oscillation), solve again on a finer mesh, up to a cap (radial: twice the "
                        "cells; 2D/3D: the mesh refined where A varies); off: report it 'unresolved' "
                        "(default: auto for steady radial and 2D runs, off otherwise)")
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


def add_verbosity(p) -> None:
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines and no closing sentence")
    p.add_argument("-v", "--verbose", action="store_true", help="a progress line after every step")


def add_output_folder(p, default=None) -> None:
    """--out DIR (required unless a scene's ``default``, which is its own and cleared when
    re-run) and --overwrite (dolfinx_halo.io.runfolder: one run per folder)."""
    words = f"default {default}, cleared first when it is re-run" if default else "one run per folder"
    p.add_argument("--out", required=default is None, default=None, metavar="DIR", help=f"output folder ({words})")
    p.add_argument("--overwrite", action="store_true", help="clear DIR first if it holds another run")
    add_verbosity(p)
