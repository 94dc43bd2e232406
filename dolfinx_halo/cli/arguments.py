"""From parsed arguments to what runs: the Case of `solve`, a scene's overrides
and its --set NAME=VALUE parameters."""

from dataclasses import fields, replace
from typing import Any

from ..case import Case, case_data_from_file
from ..geometry import Geometry, get_geometry
from ..parameters import Parameters
from .options import MODEL_OPTIONS, UsageError


#: Case fields that `solve` options set directly (option dest == field)
CASE_OPTIONS = ("cells", "mesh", "degree", "vdegree", "dt", "rtol", "cfl", "solver", "newton_tol", "tol", "T_max",
                "max_steps", "output_interval", "checkpoint_interval", "refine")


def case_from_args(args, ranks=1) -> Case:
    """The Case of `solve`: --config's (or the defaults), then every option given."""
    fields_, params = case_data_from_file(args.config) if args.config else ({}, {})
    changes = {name: getattr(args, name) for name in CASE_OPTIONS if getattr(args, name) is not None}
    if args.geometry is not None:
        changes["geometry"] = args.geometry
    if args.no_stability:
        changes["stability"] = False
    if args.no_diagnose:
        changes["diagnose"] = False
    if args.no_from_start:
        changes["from_start"] = False
    if args.T is not None:
        changes.update(T=args.T, steady=False)
    elif args.steady:
        changes.update(T=None, steady=True)
    given = {**fields_, **changes}
    if given.get("geometry") is None:
        raise UsageError("--geometry is required (or a --config that names one)")
    if given.get("T") is None and not given.get("steady"):
        raise UsageError("one of --T or --steady is required (or a --config that gives one)")
    case = Case(params=Parameters(**{**params, **model_changes(args)}), **given)  # validated: ValueError, exit 2
    most = case.geometry_object().max_ranks(case.cells)
    if most is not None and ranks > most:
        raise UsageError(f"{case.cells} cells cannot be shared by {ranks} ranks: use more --cells or fewer ranks")
    return case


def discretisation_overrides(args) -> dict[str, Any]:
    """The Case fields a scene's options change (None: the scene's own)."""
    overrides = {k: getattr(args, k) for k in CASE_OPTIONS}
    overrides["geometry"] = getattr(args, "geometry", None)
    if args.no_stability:
        overrides["stability"] = False
    return overrides


def parameter_settings(pairs) -> dict[str, Any]:
    """{name: value} of --set NAME=VALUE (UsageError for an unknown name or a bad value)."""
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


def boundaries_setup(args) -> tuple[Geometry, Parameters, tuple[tuple[float, ...], tuple[float, ...]]]:
    """(geometry, base Parameters, box) of `boundaries`: the graded radial mesh, the model
    options given (Gamma and V0 are the continuation's), the (Gamma, V0) box."""
    for name, (lo, hi) in (("--Gamma-range", args.Gamma_range), ("--V0-range", args.V0_range)):
        if not 0 < lo < hi:
            raise UsageError(f"{name} {lo:g} {hi:g}: give 0 < LO < HI")
    base = replace(Parameters(), **model_changes(args))  # validated (ValueError: one line, exit 2)
    return get_geometry(args.geometry).meshed("graded"), base, (tuple(args.Gamma_range), tuple(args.V0_range))


def model_changes(args) -> dict[str, Any]:
    """{Parameters field: value} of the model options given."""
    changes = {name: getattr(args, name) for name, *_ in MODEL_OPTIONS if getattr(args, name) is not None}
    if args.relaxation is not None:
        changes["relaxation"] = args.relaxation
    return changes
