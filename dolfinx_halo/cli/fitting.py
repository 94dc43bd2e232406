"""The `fit` command: the model's parameters from measured radial profiles
(dolfinx_halo.studies.fit), every bad input refused in one line (exit 2)."""

from dataclasses import replace
from typing import Any

from ..geometry import RADIAL
from ..io import progress
from ..io.files import json_line
from ..parameters import Parameters
from ..studies.fit.noise import NOISE_MODELS
from .arguments import parameter_settings
from .options import UsageError, add_output_folder, non_negative_int, positive_int


def arguments(p) -> None:
    data = p.add_mutually_exclusive_group(required=True)
    data.add_argument("--profile", action="append", metavar="FILE",
                      help="a CSV profile with columns r,intensity[,weight] (r in droplet radii, or in micrometres "
                           "with --radius); repeat for several droplets")
    data.add_argument("--image", action="append", metavar="FILE",
                      help="a microscope image of a droplet (.tif, .tiff: also a z-stack, its largest section "
                           "taken at the height its sections' radii place it, and ImageJ or OME pixel sizes; .png): "
                           "the droplet found, its azimuthal average the profile (written to DIR/profile.csv); "
                           "repeat for several droplets")
    p.add_argument("--velocity", default=None, metavar="FILE",
                   help="a measured velocity profile of the first droplet (PIV, a kymograph): CSV with columns "
                        "r,v[,weight], r as its density's, v the radial velocity in the model's units "
                        "(v / (lambda r0), negative inward), fitted jointly: it tells Gamma from V0")
    p.add_argument("--frap", default=None, metavar="FILE",
                   help="a FRAP recovery of the first droplet: CSV with columns t,F[,weight], t since the bleach "
                        "in the model's unit 1 / lambda, F the bleached region's fluorescence normalised to 0 just "
                        "after the bleach and 1 before it; fitted jointly: it measures the turnover Gamma")
    p.add_argument("--frap-region", default="0,0.3", metavar="R1,R2",
                   help="with --frap: the bleached shell R1 < R < R2 in droplet radii (R1 = 0: a central spot; "
                        "default 0,0.3)")
    p.add_argument("--background", type=float, default=None, metavar="VALUE",
                   help="with --image: the background intensity to subtract (default: the median beyond "
                        "1.15 droplet radii)")
    p.add_argument("--radius", action="append", type=float, default=None, metavar="UM",
                   help="the droplet radius in micrometres, once per --profile or --image in the same order (r is "
                        "then in micrometres, and the droplets share v0 / lambda: V0 scales as 1 / radius; an "
                        "image's own pixel size gives it otherwise)")
    p.add_argument("--noise", choices=NOISE_MODELS, default="additive",
                   help="the noise model: additive (one size everywhere), proportional (a fixed relative error) "
                        "or poisson (photon counts, with the background's); the weights come from the model's "
                        "means, refitted until they settle (default additive)")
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


def prepare(args, comm) -> tuple[list[Any], list[str], dict[str, Any]]:
    """(profiles or ImageProfiles, names, {name: value} of --fix and --start) of the command line, each checked."""
    from ..studies.fit import check_request, profile_images, read_profile

    radii = args.radius or []
    images: list[Any]  # the ImageProfiles, or the Profiles read
    if args.background is not None and not args.image:
        raise UsageError("--background is for --image")
    if args.image:
        images = profile_images(args.image, radii or None, args.background)  # (ValueError: one line)
        profiles = [i.profile for i in images]
    else:
        if radii and len(radii) != len(args.profile):
            raise UsageError(f"give one --radius per --profile ({len(args.profile)} profiles, {len(radii)} radii)")
        profiles = images = [read_profile(path, radii[k] if radii else None) for k, path in enumerate(args.profile)]
    names = [n.strip() for n in args.fit.split(",") if n.strip()]
    fixed, start = _pairs(args.fix, "--fix"), _pairs(args.start, "--start")
    both = sorted(set(fixed) & set(names))
    if both:
        raise UsageError(f"{', '.join(both)} cannot be both fitted and fixed")
    stray = sorted(set(start) - set(names))
    if stray:
        raise UsageError(f"--start gives {', '.join(stray)}, which is not fitted (--fit {args.fit})")
    check_request(profiles, names, replace(Parameters(), **fixed, **start))  # validated: ValueError is one line
    if args.velocity is not None:
        from ..studies.fit import read_velocity

        read_velocity(args.velocity, profiles[0].radius_um)  # (ValueError: one line, before any work)
    if args.frap is not None:
        from ..studies.fit import read_recovery

        read_recovery(args.frap, frap_region(args.frap_region))  # (ValueError: one line, before any work)
    return images, names, {**fixed, **start}


def frap_region(text) -> tuple[float, float]:
    """(R1, R2) of --frap-region (UsageError, one line, for anything but two numbers)."""
    try:
        R1, R2 = (float(t) for t in text.split(","))
    except ValueError:
        raise UsageError(f"--frap-region takes two radii R1,R2 (droplet radii), not {text!r}") from None
    return R1, R2


def call(args, prepared, comm, log) -> int:
    from .. import api

    data, names, values = prepared  # --fix and --start both set the Parameters the fit starts from
    given = {"images": data} if args.image else {"profiles": data}
    result = api.fit(geometry=args.geometry, names=names, fixed=values, cells=args.cells, starts=args.starts,
                     bootstrap=args.bootstrap, out=args.out, comm=comm, noise=args.noise, velocity=args.velocity,
                     frap=args.frap, frap_region=frap_region(args.frap_region), **given)
    summary: Any  # fit.json's dict (written: --out is required)
    summary, boot = result.summary, result.bootstrap
    log(json_line({"estimates": summary["estimates"], "standard_errors": summary["standard_errors"],
                   "verdicts": summary["verdicts"], "residual_norm": summary["residual_norm"],
                   "wall_s": summary["wall_s"]}))
    if progress.verbosity() > 0:
        made = ", profile.csv (the images' profiles)" if args.image else ""
        made += (", velocity.png" if args.velocity else "") + (", recovery.png" if args.frap else "")
        log(result.words + f" Files in {args.out}: fit.json, fit.png, fitted.csv, case.json{made}.")
        if boot:
            ratios = {n: r for n, r in boot["ratio"].items() if r is not None}
            off = [n for n, r in ratios.items() if not 0.7 <= r <= 1.3]
            log(f"bootstrap ({boot['refits']} refits, {boot['failed']} failed): Gauss-Newton / bootstrap standard "
                "error " + ", ".join(f"{n} {r:.2f}" for n, r in ratios.items())
                + (f"; for {', '.join(off)} the standard errors do not describe the spread (the cost is not "
                   "quadratic there): read the profile intervals" if off else ""))
    return 0
