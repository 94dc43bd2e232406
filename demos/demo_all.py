"""demo_all: every scene at its quick resolution, and an index of their figures.

Runs each demo_* scene (but this one) with --quick into results/demo_all/NAME
and writes results/demo_all/index.md: for each scene its description, its
wall time, its figures (PNG) and its verdict.json or summary.json facts.
"""

import json
import os
import time

from mpi4py import MPI


def run(case, out, comm=MPI.COMM_WORLD, log=print) -> dict[str, float]:
    from dolfinx_halo import scenes

    modules = {k: m for k, m in scenes.available().items() if k != "demo_all"}
    if comm.rank == 0:
        os.makedirs(out, exist_ok=True)
    lines = ["# dolfinx_halo: every scene at its quick resolution", "",
             f"Made by `python -m dolfinx_halo demo_all` on {comm.size} rank(s). "
             "Each scene's full resolution: `python -m dolfinx_halo NAME`; see REPRODUCTION.md.", ""]
    walls = {}
    for name, module in modules.items():
        log(f"== {name}")
        t0 = time.perf_counter()
        scenes.run_scene(name, os.path.join(out, name), quick=True, comm=comm, log=log)
        walls[name] = time.perf_counter() - t0
        if comm.rank == 0:
            lines += _entry(name, scenes.describe(module), os.path.join(out, name), walls[name])
    if comm.rank == 0:
        with open(os.path.join(out, "index.md"), "w") as f:
            f.write("\n".join(lines) + "\n")
    comm.barrier()
    return {"scenes": len(walls), "wall_s": sum(walls.values())}


def _entry(name, description, folder, wall):
    lines = [f"## {name}", "", f"{description} ({wall:.1f} s)", ""]
    for png in sorted(p for p in os.listdir(folder) if p.endswith(".png")):
        lines.append(f"![{name} {png}]({name}/{png})")
    facts = os.path.join(folder, "verdict.json")
    if not os.path.exists(facts):
        facts = os.path.join(folder, "summary.json")
    if os.path.exists(facts):
        with open(facts) as f:
            data = json.load(f)
        keys = ("peak_r", "peak_A", "steady", "merge_time", "t_end")
        shown = data if "verdict" in facts else {k: data[k] for k in keys if k in data}
        lines += ["", "```json", json.dumps(shown, indent=1, sort_keys=True)[:3000], "```"]
    return lines + [""]
