"""The evidence behind an answer: the checks of a run's final state, and
:func:`judge`, the one place that turns failed checks into a status.

A state a strategy found ('steady', 'completed') is only reported as such when
every check passes; otherwise it is 'unresolved' ('diverged' for non-finite
values) and the message names the failed checks and what would fix them. The
checks (all collective, cheap next to a solve; why each exists and what was
measured: docs/numerics.md, "Checks"):

finite       V, A, e finite on every rank.
positivity   min A >= -POSITIVITY max A outside the centre core.
centre_core  (information) min A inside that core against max A outside it.
layer        cells across the boundary layer V0 / max(1, Gamma).
oscillation  grid-scale extrema of A outside a wider core.
residual     (steady) |F| / |F(uniform state)| of the discrete steady equations.
balance_A    (steady) Gamma int A = B |Omega| + influx of A.
balance_e    (steady) int k(e)(1 - e) + influx of e = 0.
centre_law   (steady, graded) a singular centre's fitted exponents = its regime's law.

Strategies add their own (time_error, time_step); thresholds are module
constants, and each check reports its value and limit.
"""

from dataclasses import dataclass
from typing import Any

import numpy as np
from mpi4py import MPI

from ..centre import AGREE, centre_report
from ..compat import cell_dofs

#: min A >= -POSITIVITY max A
POSITIVITY = 1e-2
#: relative defect of the steady balances
BALANCE = 1e-2
#: cells across the boundary layer V0 / max(1, Gamma)
LAYER_CELLS = 1.0
#: a grid extremum deviates from its neighbours' mean by this fraction of the range of A
OSCILLATION = 0.1
#: the centre cores left out of positivity and of oscillation, in cells (a singular centre
#: over- and undershoots over a fixed number of cells at every resolution)
POSITIVITY_CORE_CELLS = 4.0
CORE_CELLS = 7.0
#: steady residual of a state found by the pseudo-time loop (its certificate is on rates)
PSEUDO_TIME_RESIDUAL = 1e-5
#: time accuracy of a transient answer: its estimated relative error in A at most this
TIME_ERROR = 0.02


@dataclass
class Check:
    name: str
    value: float
    limit: float
    ok: bool
    fix: str = ""

    def as_dict(self) -> dict[str, Any]:
        return {"value": _finite_or_none(self.value), "limit": self.limit, "ok": bool(self.ok),
                **({"fix": self.fix} if not self.ok and self.fix else {})}


def _finite_or_none(x):
    x = float(x)
    return x if np.isfinite(x) else None


def apply_checks(model, result, residual_limit=PSEUDO_TIME_RESIDUAL, measured_residual=None, assess_state=True) -> Any:
    """Attach the checks of the model's state (with ``assess_state``) to
    ``result``, after those the strategy made, and set its status: a found
    answer that fails a check, or a run a tracker stopped on a failed check
    ('stopped'), becomes 'unresolved' ('diverged' if not finite), the failed
    checks and their fixes in the message."""
    if result.status == "diverged":
        return result
    own = dict(result.checks)
    if assess_state:
        steady = result.status == "steady" and result.found
        checks = assess(model, steady, measured_residual, residual_limit)
        result.checks = {**{c.name: c.as_dict() for c in checks}, **own}  # the strategy's own come last
    # the strategy's own failed checks first (a check that stopped the run, too few steps, ...)
    failed = sorted(((name, c) for name, c in result.checks.items() if not c["ok"]), key=lambda i: i[0] not in own)
    if failed and (result.found or result.status == "stopped"):
        result.status = "diverged" if any(name == "finite" for name, _ in failed) else "unresolved"
        words = "; ".join(f"{name} ({c['fix']})" if c.get("fix") else name for name, c in failed)
        result.add_message(f"failed checks: {words}")
    return result


def finite(model) -> bool:
    """True when V, A and e are finite on every rank."""
    local = all(bool(np.all(np.isfinite(u.x.array))) for u in (model.V, model.A, model.e))
    return bool(model.comm.allreduce(local, op=MPI.LAND))


def extremes(model, where=None) -> tuple[float, float]:
    """(min A, max A) over all ranks, of the owned dofs (or those of the mask ``where``)."""
    n = model.Q.dofmap.index_map.size_local
    a = model.A.x.array[:n] if where is None else model.A.x.array[where]
    lo = float(a.min()) if a.size else np.inf
    hi = float(a.max()) if a.size else -np.inf
    return model.comm.allreduce(lo, op=MPI.MIN), model.comm.allreduce(hi, op=MPI.MAX)


def assess(model, steady, residual=None, residual_limit=PSEUDO_TIME_RESIDUAL) -> list[Check]:
    """The checks of the model's current state (a list of Check); ``steady``
    adds the steady-state ones: ``residual`` is the relative steady residual
    if the strategy measured it (else it is computed here), ``residual_limit``
    its bound."""
    cells = model.cells
    if not finite(model):
        return [Check("finite", 0.0, 1.0, False, "non-finite values: the run diverged")]
    checks = [Check("finite", 1.0, 1.0, True)]
    pairs, tested, outside = _masks(model)
    lo, hi = extremes(model, outside)
    ratio = -lo / hi if hi > 0 else np.inf
    checks.append(Check("positivity", ratio, POSITIVITY, ratio <= POSITIVITY,
                        f"min A = {lo:.3g} against max A = {hi:.3g}: an unresolved front or layer; use "
                        f"--cells {2 * cells} or more (or --refine auto)"))
    core = np.zeros(len(outside), dtype=bool)
    n_owned = model.Q.dofmap.index_map.size_local
    core[:n_owned] = ~outside[:n_owned]
    core_lo, _ = extremes(model, core)
    checks.append(Check("centre_core", core_lo / hi if hi > 0 and np.isfinite(core_lo) else 0.0,
                        -POSITIVITY, True))
    p = model.params
    width = p.V0 / max(1.0, p.Gamma)
    h = model.h_boundary()
    across = width / h
    need = int(np.ceil(LAYER_CELLS * cells * h / width)) if width > 0 else cells
    checks.append(Check("layer", across, LAYER_CELLS, across >= LAYER_CELLS,
                        f"the boundary layer V0 / max(1, Gamma) = {width:.3g} has {across:.2g} cells: use "
                        f"--cells >= {max(need, cells + 1)} (or --refine auto)"))
    count = grid_extrema(model, pairs, tested, lo, hi)
    checks.append(Check("oscillation", count, 0, count == 0,
                        f"{count} grid-scale extrema of A (node-to-node oscillation or a peak narrower "
                        f"than the cells): use --cells {2 * cells} or more (or --refine auto)"))
    if steady:
        if residual is None:
            residual = model.steady_system().relative_residual()
        checks.append(Check("residual", residual, residual_limit, bool(residual <= residual_limit),
                            "the steady equations are not solved: a smaller --tol, or --solver newton"))
        dA, de = balances(model)
        checks.append(Check("balance_A", dA, BALANCE, bool(dA <= BALANCE),
                            f"Gamma int A != B |Omega| + influx by {100 * dA:.2g} %: under-resolved; use "
                            f"--cells {2 * cells} or more (or --refine auto)"))
        checks.append(Check("balance_e", de, BALANCE, bool(de <= BALANCE),
                            f"int k(e)(1 - e) != -influx of e by {100 * de:.2g} %: under-resolved; use "
                            f"--cells {2 * cells} or more (or --refine auto)"))
        if model.geometry.inner_end is not None:  # a graded mesh resolves the centre's power laws
            checks.append(centre_law(model))
    return checks


def centre_law(model) -> Check:
    """(steady, graded) A singular centre's fitted exponents of A, e and the flow
    against its regime's local law (dolfinx_halo.centre): a gap beyond AGREE means
    the centre is not resolved, whatever the balances say."""
    profile = model.geometry.profile(model.state())
    gap, regime = 0.0, None
    if model.comm.rank == 0:
        report = centre_report(profile, model.params, model.geometry.dim)
        if report["singular"]:
            gap, regime = report["law_disagreement"], report["regime"]
    gap, regime = model.comm.bcast((gap, regime), root=0)
    return Check("centre_law", gap, AGREE, bool(gap <= AGREE),
                 f"the singular centre's fitted exponents (A, e, V) differ from the {regime} law's by "
                 f"{100 * gap:.2g} % (limit {100 * AGREE:.0f} %): the centre is not resolved")


def balances(model) -> tuple[float, float]:
    """Relative defects of the steady balances of A and e (integrate the
    transport equations over the domain at a steady state; what flows out into a
    centre the mesh leaves out counts as a loss)."""
    f = model.functionals
    d = f.diagnostics()
    p = model.params
    supply = p.B * d["volume"] + d["influx_A"]
    dA = abs(p.Gamma * d["mesh_mass"] + d["outflux_A"] - supply) / max(abs(supply), 1e-300)
    relax = f.integrate("relaxation")
    de = abs(relax + d["influx_e"] - d["outflux_e"]) / max(abs(d["influx_e"]), abs(relax), 1e-300)
    return float(dA), float(de)


def grid_extrema(model, pairs, tested, lo, hi) -> int:
    """Number of grid-scale extrema of A over all ranks: dofs that are strict
    extrema of their cell neighbours and differ from the neighbours' mean by
    more than OSCILLATION of the range (lo, hi) of A outside the core."""
    local = int(np.count_nonzero(_extremal(model, pairs, tested, lo, hi)))
    return int(model.comm.allreduce(local, op=MPI.SUM))


def oscillating(model) -> np.ndarray:
    """The local dofs of A that the 'oscillation' check counts (a boolean mask)."""
    pairs, tested, outside = _masks(model)
    lo, hi = extremes(model, outside)
    return _extremal(model, pairs, tested, lo, hi)


def _extremal(model, pairs, tested, lo, hi) -> np.ndarray:
    i, j = pairs
    a = model.A.x.array
    n = len(a)
    nb_max, nb_min = np.full(n, -np.inf), np.full(n, np.inf)
    nb_sum, nb_cnt = np.zeros(n), np.zeros(n)
    np.maximum.at(nb_max, i, a[j])
    np.minimum.at(nb_min, i, a[j])
    np.add.at(nb_sum, i, a[j])
    np.add.at(nb_cnt, i, 1.0)
    span = hi - lo
    if not span > 0:
        return np.zeros(n, dtype=bool)
    mean = np.divide(nb_sum, nb_cnt, out=np.copy(a), where=nb_cnt > 0)
    strict = (a > nb_max) | (a < nb_min)
    significant = np.abs(a - mean) > OSCILLATION * span
    return strict & significant & tested


def _masks(model):
    """((i, j) cell-neighbour dof pairs of A's space, the owned dofs the
    oscillation test looks at (not on the assembling boundary, not in its
    core), the owned dofs outside the positivity core)."""
    Q = model.Q
    cd = cell_dofs(Q)
    k = cd.shape[1]
    a, b = np.meshgrid(np.arange(k), np.arange(k), indexing="ij")
    off = a != b
    pairs = cd[:, a[off]].ravel(), cd[:, b[off]].ravel()
    n_owned = Q.dofmap.index_map.size_local
    r = model.geometry.distance_from_centre(Q.tabulate_dof_coordinates())
    outside = np.zeros(len(model.A.x.array), dtype=bool)
    outside[:n_owned] = True
    core = model.geometry.core_radius
    outside[r < core(model.cells, POSITIVITY_CORE_CELLS - 0.5)] = False
    tested = outside.copy()
    tested[r < core(model.cells, CORE_CELLS - 0.5)] = False
    tested[np.concatenate([bc_dofs(bc) for bc in model.bcs_A])] = False
    return pairs, tested, outside


def bc_dofs(bc) -> np.ndarray:
    """The local dof indices of a DirichletBC (dolfinx 0.5 and 0.9)."""
    dofs = bc.dof_indices()
    return np.asarray(dofs[0] if isinstance(dofs, tuple) else dofs)
