"""The `fit` command: the model's parameters from measured radial profiles
(dolfinx_halo.studies.fit), every bad input refused in one line (exit 2)."""

from dataclasses import replace
from typing import TYPE_CHECKING, Any

from ..geometry import RADIAL
from ..io import progress
from ..io.files import json_line
from ..parameters import Parameters
from .arguments import parameter_settings
from .options import UsageError, add_output_folder, non_negative_int, positive_int

if TYPE_CHECKING:
    from ..studies.fit import Profile


def arguments(p) -> None:
    p.add_argument("--profile", action="append", required=True, metavar="FILE",
                   help="a CSV profile with columns r,intensity[,weight] (r in droplet radii, or in micrometres "
                        "with --radius); repeat for several droplets")
    p.add_argument("--radius", action="append", type=float, default=None, metavar="UM",
                   help="the droplet radius in micrometres, once per --profile in the same order (r is then in "
                        "micrometres, and the droplets share v0 / lambda: V0 scales as 1 / radius)")
    p.add_argument("--geometry", choices=RADIAL, default="sphere",
                   help="the radial reduction (default sphere)")
    p.add_argument("--fit", default="Gamma,V0,alpha", metavar="NAMES",
                   help="the fitted parameters, comma-separated (default Gamma,V0,alpha)")
    p.add_argument("--fix", default="", metavar="NAME=VALUE,...",
                   help="values of parameters that are not fitted (the model's defaults otherwise, e.g. M=0,B=0)")
    p.add_argument("--start", default="", metavar="NAME=VALUE,...",
                   help="initial values of fitted parameters (the centre of the coarse grid of starts)")
    p.add_argument("--cells", type=positive_int, default=None, help="radial cells of the graded mesh (default 200)")
    p.add_argument("--starts", type=positive_int, default=None,
                   help="local searches, from the cheapest points of the coarse grid (default 3)")
    p.add_argument("--bootstrap", type=non_negative_int, default=0, metavar="N",
                   help="also refit N parametric bootstrap data sets and compare their spread with the "
                        "standard errors (default 0)")
    add_output_folder(p)


def _pairs(text, option):
    pairs = [t for t in text.split(",") if t.strip()]
    try:
        return parameter_settings(pairs)
    except UsageError as err:
        raise UsageError(str(err).replace("--set", option)) from None


def prepare(args, comm) -> tuple[list["Profile"], list[str], dict[str, Any]]:
    """(profiles, names, {name: value} of --fix and --start) of the command line, each checked."""
    from ..studies.fit import check_request, read_profile

    radii = args.radius or []
    if radii and len(radii) != len(args.profile):
        raise UsageError(f"give one --radius per --profile ({len(args.profile)} profiles, {len(radii)} radii)")
    profiles = [read_profile(path, radii[k] if radii else None) for k, path in enumerate(args.profile)]
    names = [n.strip() for n in args.fit.split(",") if n.strip()]
    fixed, start = _pairs(args.fix, "--fix"), _pairs(args.start, "--start")
    both = sorted(set(fixed) & set(names))
    if both:
        raise UsageError(f"{', '.join(both)} cannot be both fitted and fixed")
    stray = sorted(set(start) - set(names))
    if stray:
        raise UsageError(f"--start gives {', '.join(stray)}, which is not fitted (--fit {args.fit})")
    check_request(profiles, names, replace(Parameters(), **fixed, **start))  # validated: ValueError is one line
    return profiles, names, {**fixed, **start}


def call(args, prepared, comm, log) -> int:
    from .. import api

    profiles, names, values = prepared  # --fix and --start both set the Parameters the fit starts from
    result = api.fit(profiles, args.geometry, names, fixed=values, cells=args.cells, starts=args.starts,
                     bootstrap=args.bootstrap, out=args.out, comm=comm)
    data: Any  # fit.json's dict (written: --out is required)
    data, boot = result.summary, result.bootstrap
    log(json_line({"estimates": data["estimates"], "standard_errors": data["standard_errors"],
                   "verdicts": data["verdicts"], "residual_norm": data["residual_norm"], "wall_s": data["wall_s"]}))
    if progress.verbosity() > 0:
        log(result.words + f" Files in {args.out}: fit.json, fit.png, fitted.csv, case.json.")
        if boot:
            ratios = {n: r for n, r in boot["ratio"].items() if r is not None}
            off = [n for n, r in ratios.items() if not 0.7 <= r <= 1.3]
            log(f"bootstrap ({boot['refits']} refits, {boot['failed']} failed): Gauss-Newton / bootstrap standard "
                "error " + ", ".join(f"{n} {r:.2f}" for n, r in ratios.items())
                + (f"; for {', '.join(off)} the standard errors do not describe the spread (the cost is not "
                   "quadratic there): read the profile intervals" if off else ""))
    return 0
