"""Scenes made of a few runs side by side (a parameter varied over a handful
of values): each variant is a Case run into its own folder (summary.json,
profile.csv, fields.xdmf), and the family writes table.json (one row a variant)."""

import os
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from mpi4py import MPI

from ..case import Case
from ..io.files import write_json
from ..simulation import run
from ..driver.result import stability_facts
from .sweep import classify

#: summary.json keys copied into table.csv
TABLE_KEYS = ("peak_r", "peak_A", "centre_A", "min_A", "max_e", "mean_A", "mean_e", "t_end", "steps",
              "steady", "status", "solver", "residual", "message", "wall_s", "reached_from_start")


@dataclass
class Variant:
    label: str
    case: Case


def with_params(case, label, **changes) -> Variant:
    """Variant ``label`` of ``case`` with parameter values ``changes``."""
    return Variant(label, replace(case, params=replace(case.params, **changes)))


def run_family(variants, out, comm=MPI.COMM_WORLD, log=print,
               observers=None) -> tuple[list[dict[str, Any]], dict[str, dict[str, np.ndarray]]] | tuple[None, None]:
    """Run every Variant into out/LABEL; returns (rows, profiles) on rank 0
    (rows: dicts with the label, the parameters, TABLE_KEYS, 'location' and
    'max_outward_V'; profiles: {label: columns}), (None, None) elsewhere. A
    variant whose solve fails (non-finite values: it blew up) gets a row with
    location 'diverged' and the error, and no profile. ``observers(label)``,
    if given, returns the time-loop observers of a variant. Each row also has
    the variant's linear stability ('stable', 'max_growth', 'oscillatory';
    None where not computed)."""
    rows, profiles = [], {}
    for v in variants:
        folder = os.path.join(out, v.label)
        result = run(v.case, folder, comm=comm, log=log, observers=observers(v.label) if observers else ())
        summary: Any = result.summary
        if summary["status"] == "diverged":  # collective: every rank's solve failed alike
            log(f"{v.label}: diverged: {summary['message']}")
            rows.append({"label": v.label, **v.case.params.as_dict(), "geometry": v.case.geometry,
                         "location": "diverged", "steady": False, "status": "diverged",
                         "error": summary["message"]})
            continue
        if comm.rank != 0:
            continue
        profile: Any = result.profile
        profiles[v.label] = profile
        row = {"label": v.label, **{k: summary["params"][k] for k in ("alpha", "Gamma", "V0", "M", "B", "nu",
                                                                     "e_b")},
               "relaxation": summary["params"]["relaxation"], "geometry": summary["geometry"]}
        row.update({k: summary[k] for k in TABLE_KEYS})
        row["location"] = classify(profile["r"], profile["A"]) if summary["steady"] else "not steady"
        row["max_outward_V"] = float(np.max(profile["V"]))
        row["start"] = (summary.get("from_start") or {}).get("kind")  # what the uniform start does
        row["stable"], row["max_growth"], row["oscillatory"] = stability_facts(summary.get("stability"))
        rows.append(row)
        log(f"{v.label}: {row['location']}, peak R = {row['peak_r']:.3f}, A = {row['peak_A']:.4g}, "
            f"status {row['status']} ({row['solver'] if v.case.steady else 'transient'})"
            + ("" if row["stable"] is None else (", linearly stable" if row["stable"] else ", UNSTABLE")))
    if comm.rank == 0:
        write_json(os.path.join(out, "table.json"), rows, MPI.COMM_SELF)
    comm.barrier()
    return (rows, profiles) if comm.rank == 0 else (None, None)


def publish_verdict(out, verdict, comm=MPI.COMM_WORLD) -> Any:
    """Write rank 0's ``verdict`` (a scene's measured facts) to out/verdict.json
    and return it on every rank."""
    verdict = comm.bcast(verdict, root=0)
    write_json(os.path.join(out, "verdict.json"), verdict, comm)
    return verdict
