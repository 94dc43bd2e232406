"""The evidence behind an answer: checks of a run's final state, and the
per-step guard of time-accurate runs.

A state found by a strategy of the driver ('steady', 'completed') is only
reported as such when every check passes; otherwise the run is 'unresolved'
(or 'diverged' for non-finite values) and the message names the failed checks
and what would fix them. The checks (all collective, cheap next to a solve):

finite        V, A, e finite on every rank.
residual      (steady) |F(V, A, e)| / |F(uniform state)| of the discrete
              steady equations (dolfinx_halo.forms.steady), for every steady
              strategy: the pseudo-time rates are not the residual.
positivity    min A >= -POSITIVITY * max A outside the centre core (SUPG
              undershoots at unresolved fronts and layers).
balance_A     (steady) Gamma int A = B |Omega| + influx of A (integrate
              dA/dT + div(V A) = B - Gamma A over the domain): the relative
              defect, for any alpha, M, nu, geometry.
balance_e     (steady) int k(e)(1 - e) + influx of e = 0 (the relaxation law
              integrated; linear law: mean e = 1 + d V0 e_b in the unit ball).
time_error    (radial --T runs) the answer against the same run at twice the
              step: the error of backward Euler (see TIME_ERROR).
centre_core   (information only) min A inside the positivity core against
              max A outside: below -POSITIVITY, the nodal values next to a
              singular centre are not results (peak_A, min_A included).
layer         cells across the boundary layer, width V0 / max(1, Gamma)
              (the assembled network is carried in at V0 and decays at
              Gamma, the strain relaxes at rate 1), at the boundary's h.
oscillation   grid-scale extrema of A: dofs that are strict extrema of their
              cell neighbours and differ from the neighbours' mean by more
              than OSCILLATION of the range of A. A smooth field has none (a
              peak spread over n cells deviates by ~1/n^2 of the range), so
              this also counts halos too narrow for the mesh.

The centre core is left out of positivity (within POSITIVITY_CORE_CELLS
cells of the centre) and oscillation (within CORE_CELLS): A and e may be
singular there (alpha = 0: A ~ R^(Gamma/V0 - d), unbounded when
Gamma < d V0; e ~ R^-k in the halo regime), which is the model's, not the
grid's, and no refinement resolves it: the nodes next to the singular centre
of a P1 solution over- and undershoot at every resolution, over a fixed
number of cells. Measured (sphere, alpha = 0, Gamma 0.1, V0 1.3:
A ~ R^-2.92): A / exact at nodes 1-5 is -25, 24, -7.3, 2.7, 0.70 at 40, 160
and 640 cells alike, within 2.4 % from node 6 on (Gamma 0.30, V0 0.84: -1.7,
2.4, 0.47, 1.03, 0.96; Gamma 0.1, V0 3, the grid's most singular point,
A ~ R^-2.97: -66, 65, -22, 5.9, 0.19, 1.06, within 3.5 % from node 7). The
artefact is self-similar, negative at nodes 1-3 only and non-monotone up to
node 6, wider as A tends to R^-d: so positivity leaves out 4 cells and
oscillation 7 (R < 0.175 at 40 cells); both cores shrink with h. The
balances (integrals) are unaffected.
summary.json's min_A, peak_A and center_A are over all nodes, the core's
included: where the centre is singular they are nodal values of a singular
field, not results.

Thresholds are module constants; each check reports its value and limit.
"""

from dataclasses import dataclass

import numpy as np
from mpi4py import MPI

from .compat import cell_dofs

#: min A >= -POSITIVITY max A
POSITIVITY = 1e-2
#: relative defect of the steady balances
BALANCE = 1e-2
#: cells across the boundary layer V0 / max(1, Gamma)
LAYER_CELLS = 1.0
#: a grid extremum deviates from its neighbours' mean by this fraction of the range of A
OSCILLATION = 0.1
#: the centre cores left out of positivity and of oscillation, in cells
POSITIVITY_CORE_CELLS = 4.0
CORE_CELLS = 7.0
#: steady residual of a state found by the pseudo-time loop (its certificate is on rates)
PSEUDO_TIME_RESIDUAL = 1e-5
#: transient guard: one step may change A by at most this fraction (int |A - A_old| / int A),
#: after the first INITIAL_STEPS steps and INITIAL_TIME (half the strain relaxation time: a
#: discontinuous initial state, e.g. demo_merge's copies, relaxes within it at any dT, which
#: backward Euler damps); a run of fewer than MIN_STEPS steps is not resolved in time at all
STEP_CHANGE = 0.05
INITIAL_STEPS = 2
INITIAL_TIME = 0.5
MIN_STEPS = 4
#: time accuracy of a radial --T run (dolfinx_halo.timestepping.time_accuracy): the answer at dT
#: and the answer of the same run at 2 dT differ (backward Euler: about the error at dT) by at most
#: this fraction, in int |A| and in the peak of A
TIME_ERROR = 0.02


@dataclass
class Check:
    name: str
    value: float
    limit: float
    ok: bool
    fix: str = ""

    def as_dict(self):
        return {"value": _finite_or_none(self.value), "limit": self.limit, "ok": bool(self.ok),
                **({"fix": self.fix} if not self.ok and self.fix else {})}


def _finite_or_none(x):
    x = float(x)
    return x if np.isfinite(x) else None


def finite(model):
    """True when V, A and e are finite on every rank."""
    local = all(bool(np.all(np.isfinite(u.x.array))) for u in (model.V, model.A, model.e))
    return bool(model.comm.allreduce(local, op=MPI.LAND))


def extremes(model, where=None):
    """(min A, max A) over all ranks, of the owned dofs (or those of the mask ``where``)."""
    n = model.Q.dofmap.index_map.size_local
    a = model.A.x.array[:n] if where is None else model.A.x.array[where]
    lo = float(a.min()) if a.size else np.inf
    hi = float(a.max()) if a.size else -np.inf
    return model.comm.allreduce(lo, op=MPI.MIN), model.comm.allreduce(hi, op=MPI.MAX)


def _masks(model):
    """Cached (i, j, tested, outside): cell-neighbour dof pairs of A's space,
    the owned dofs the oscillation test looks at (not on the assembling
    boundary, not in the core) and the owned dofs outside the core."""
    if not hasattr(model, "_check_masks"):
        model._check_masks = _dof_pairs(model)
    return model._check_masks


def assess(model, steady, residual=None, residual_limit=PSEUDO_TIME_RESIDUAL):
    """The checks of the model's current state (a list of Check); ``steady``
    adds the steady-state ones: ``residual`` is the relative steady residual
    if the strategy measured it (else it is computed here), ``residual_limit``
    its bound (a Newton run's own tolerance)."""
    cells = model.cells
    if not finite(model):
        return [Check("finite", 0.0, 1.0, False, "non-finite values: the run diverged")]
    checks = [Check("finite", 1.0, 1.0, True)]
    _, _, _, outside = _masks(model)
    lo, hi = extremes(model, outside)
    ratio = -lo / hi if hi > 0 else np.inf
    checks.append(Check("positivity", ratio, POSITIVITY, ratio <= POSITIVITY,
                        f"min A = {lo:.3g} against max A = {hi:.3g}: an unresolved front or layer; use "
                        f"--cells {2 * cells} or more (or --refine auto)"))
    # information, never a failure: min A in the positivity core against max A outside it (a
    # singular centre over- and undershoots there at every resolution; see the module docstring)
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
    count = grid_extrema(model, lo, hi)
    checks.append(Check("oscillation", count, 0, count == 0,
                        f"{count} grid-scale extrema of A (node-to-node oscillation or a peak narrower "
                        f"than the cells): use --cells {2 * cells} or more (or --refine auto)"))
    if steady:
        if residual is None:
            residual = steady_residual(model)
        checks.append(Check("residual", residual, residual_limit, bool(residual <= residual_limit),
                            "the steady equations are not solved: a smaller --tol, or --solver newton"))
        dA, de = balances(model)
        checks.append(Check("balance_A", dA, BALANCE, bool(dA <= BALANCE),
                            f"Gamma int A != B |Omega| + influx by {100 * dA:.2g} %: under-resolved; use "
                            f"--cells {2 * cells} or more (or --refine auto)"))
        checks.append(Check("balance_e", de, BALANCE, bool(de <= BALANCE),
                            f"int k(e)(1 - e) != -influx of e by {100 * de:.2g} %: under-resolved; use "
                            f"--cells {2 * cells} or more (or --refine auto)"))
    return checks


def balances(model):
    """Relative defects of the steady balances of A and e (see the module docstring)."""
    d = model.diagnostics()
    p = model.params
    supply = p.B * d["volume"] + d["influx_A"]
    dA = abs(p.Gamma * d["mass"] - supply) / max(abs(supply), 1e-300)
    relax = model.integrate("relaxation")
    de = abs(relax + d["influx_e"]) / max(abs(d["influx_e"]), abs(relax), 1e-300)
    return float(dA), float(de)


def steady_residual(model):
    """|F| / |F(uniform state)| of the model's state in the steady equations."""
    from .steady import reference_norm

    system = model.steady_system()
    ref = reference_norm(model, system)
    system.load()
    norm = system.solver.residual_norm()
    return float(norm / ref) if ref > 0 else float(norm)


def grid_extrema(model, lo, hi):
    """Number of grid-scale extrema of A (see the module docstring), over all
    ranks; (lo, hi) the range of A outside the core."""
    i, j, owned, _ = _masks(model)
    a = model.A.x.array
    n = len(a)
    nb_max = np.full(n, -np.inf)
    nb_min = np.full(n, np.inf)
    nb_sum = np.zeros(n)
    nb_cnt = np.zeros(n)
    np.maximum.at(nb_max, i, a[j])
    np.minimum.at(nb_min, i, a[j])
    np.add.at(nb_sum, i, a[j])
    np.add.at(nb_cnt, i, 1.0)
    span = hi - lo
    if not span > 0:
        return 0
    mean = np.divide(nb_sum, nb_cnt, out=np.copy(a), where=nb_cnt > 0)
    strict = (a > nb_max) | (a < nb_min)
    significant = np.abs(a - mean) > OSCILLATION * span
    local = int(np.count_nonzero(strict[owned] & significant[owned]))
    return int(model.comm.allreduce(local, op=MPI.SUM))


def _dof_pairs(model):
    """See _masks."""
    Q = model.Q
    cd = cell_dofs(Q)
    k = cd.shape[1]
    a, b = np.meshgrid(np.arange(k), np.arange(k), indexing="ij")
    off = a != b
    i = cd[:, a[off]].ravel()
    j = cd[:, b[off]].ravel()
    n_owned = Q.dofmap.index_map.size_local
    x = Q.tabulate_dof_coordinates()
    r = np.linalg.norm(x - model.geometry.centre_point[None, :], axis=1)
    outside = np.zeros(len(model.A.x.array), dtype=bool)
    outside[:n_owned] = True
    outside[r < (POSITIVITY_CORE_CELLS - 0.5) / model.cells] = False
    tested = outside.copy()
    tested[r < (CORE_CELLS - 0.5) / model.cells] = False
    tested[np.concatenate([bc_dofs(bc) for bc in model.bcs_A])] = False
    return i, j, tested, outside


def bc_dofs(bc):
    """The local dof indices of a DirichletBC (dolfinx 0.5 and 0.9)."""
    dofs = bc.dof_indices()
    return np.asarray(dofs[0] if isinstance(dofs, tuple) else dofs)


class StepGuard:
    """Observer of time-accurate runs (Model.advance has checked V, A, e finite):
    after every step, A >= -POSITIVITY max A (or no more negative, relative to max A, than
    the initial state was: a copied coarse state may undershoot), and the step's change int |A - A_old| at most
    STEP_CHANGE of int A (after INITIAL_STEPS). The first violation ends the run (attribute ``stop``; ``check``
    is the failed Check, ``failure`` says where and what to do)."""

    def __init__(self, change=True):
        self.stop, self.failure, self.check = False, None, None
        self.first_step, self.t0, self.bound = 0, 0.0, POSITIVITY
        self.change = change  # test the change per step (not under error control: dolfinx_halo.bdf)

    def start(self, model, state):
        self.first_step, self.t0 = state.step, state.t
        lo, hi = extremes(model)  # an initial state below the bound (a copied, coarse state) may stay so
        self.bound = max(POSITIVITY, -lo / hi if hi > 0 else 0.0)

    def __call__(self, model, state):
        if state.final or self.stop:
            return
        where = f"at T = {state.t:.6g} (step {state.step})"
        lo, hi = extremes(model)
        # the step's change int |A - A_old| against int |A| (a front crossing a node in one step at
        # Courant number 1 changes that node by the whole front: a max norm would reject every
        # accurate run with a front)
        change = state.rates[0] * state.dt * model.volume / max(abs(model.integrate("mass")), 1e-300)
        ratio = -lo / hi if hi > 0 else np.inf
        if ratio > self.bound * (1 + 1e-9):
            self._fail(Check("positivity", ratio, self.bound, False,
                             f"min A = {lo:.3g} against max A = {hi:.3g} {where}: use a smaller --dt "
                             f"(now {state.dt:.3g}) or more --cells"))
        elif self.change and change > STEP_CHANGE and state.step - self.first_step > INITIAL_STEPS and \
                state.t - self.t0 > INITIAL_TIME:
            self._fail(Check("time_step", change, STEP_CHANGE, False,
                             f"one step changed A by {change:.2g} of int A {where}: the transient is not "
                             f"resolved in time; use --dt <= {state.dt / 4:.3g}"))

    def _fail(self, check):
        self.stop, self.check = True, check
        self.failure = f"{check.name}: {check.fix}"
