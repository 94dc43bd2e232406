"""The radial model along its characteristics: what the uniform start does.

In radial symmetry the force balance integrates once, eta_bar div V + S = C(t)
uniform in R, and the unit ball's boundary flux fixes C = <S> - d V0 eta_bar
(<.> the volume mean). With D = div V = (C - S) / eta_bar a material parcel obeys

    dA/dt = B - A (Gamma + D),   de/dt = R(e) - e D,   d(volume)/dt = D volume,

local ODEs coupled only through C(t) (docs/numerics.md, "What the start does").
The mesh is made of material cells (:mod:`.cells`): an ALE mesh moving with V,
a cell born at the boundary every ``period`` = 1 / (cells V0) (one cell at the
boundary speed), the material present at T = 0 one cell (it stays uniform).
Each cell's mass obeys d(mass)/dt = B volume - Gamma mass exactly, so the march
keeps the exact mass balance; S is taken at each cell's mean values (second order
in the cell size). No convective term, no stabilisation, nothing to undershoot.
A dense cell carries (mass, 1 / A, e / A), whose laws are regular through a
blow-up (du/dt -> -M / eta_bar): the blow-up time is the root of u, not a fit.
The march stops there (what the model says past it: docs/numerics.md).

Dormand-Prince 5(4) at relative tolerance ``rtol``, the steps landing on the birth
times (the laws and the steps compiled: :mod:`.laws`).
"""

import numpy as np

from .cells import Cells
from . import laws
from .integrator import next_step, next_step_order2, rate_bounds, retry_step

#: a cell whose 1 / A falls below U_STOP and would reach 0 within BLOW_UP_WITHIN at its rate
#: blows up (exponential growth has u / |du/dt| fixed, a finite-time blow-up has it go to 0)
U_STOP, BLOW_UP_WITHIN = 1e-7, 1e-4
#: neighbouring cells together narrower than min(1 / cells, MERGE_GRADING R), their A and e within
#: MERGE_TOL of each other (relative), are merged (the flow packs cells where it slows down);
#: never a cell denser than MERGE_MAX_A
MERGE_GRADING, MERGE_TOL, MERGE_MAX_A = 0.05, 1e-2, 1e3
#: ... and only cells whose A changes by less than MERGE_RATE of itself per unit time
MERGE_RATE = 0.1
#: the cells inside FLOOR (in w = R^d: R = 1e-12, 1e-6, 1e-6 in the strip, cylinder, sphere) join the
#: innermost; a collapsing centre stays well outside it (its w = mass / A is above ~1e-7 mass when
#: the march stops at 1 / A = U_STOP)
FLOOR = {1: 1e-12, 2: 1e-12, 3: 1e-18}
#: a march whose fastest own rate times its step (at most a birth period) exceeds STIFF steps by
#: the L-stable Rosenbrock triple, else by DP5(4) (its real stability interval is ~3.3 steps' worth):
#: where the fast rate is resolved anyway (a newborn cell's compression) the explicit order 5 wins
STIFF = 3.0
#: the march's budget of max_steps steps is also one of WORK_CELLS * max_steps cells stepped (a step
#: costs ~ its cells: a ridge whose cells do not merge held 6813 of them at T = 68)
WORK_CELLS = 1000


class Characteristics:
    """The cell ODEs of one parameter set in dimension ``d`` (1 strip, 2 cylinder,
    3 sphere), from the uniform start A = 1, e = e_b; R in droplet radii (a droplet
    of radius L: the same laws with the boundary speed V0 / L)."""

    def __init__(self, params, d: int, cells: int = 100, rtol: float = 1e-7, radius: float = 1.0):
        self.p, self.d, self.cells, self.rtol = params, int(d), int(cells), float(rtol)
        self.V0 = params.V0 / float(radius)
        self.P = laws.packed(params, self.d, self.V0)

    @property
    def period(self) -> float:
        """The time between two cells born at the boundary."""
        return 1.0 / (self.cells * self.V0)

    def start(self) -> Cells:
        return Cells.uniform(self.p.e_b)

    # -- the laws along a characteristic (compiled: :mod:`.laws`) ---------------------------
    def rates(self, s: Cells, x, a, b) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """(dx, da, db, C) of the cells in the state (x, a, b)."""
        y = np.concatenate([x, a, b])
        vol, A, e, S, C = laws.stresses(y, s.inverted, self.P)
        r = laws.local(y, s.inverted, self.P, C, (vol, A, e, S))
        n = len(x)
        return r[:n], r[n:2 * n], r[2 * n:], float(C)

    def jacobian(self, s: Cells, y) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The rates' Jacobian at y = (x, a, b) as (blocks (n, 3, 3), F, c): J = blockdiag
        + F c^T (each cell is coupled to the others only through C; :func:`.laws.jacobian`)."""
        return laws.jacobian(y, s.inverted, self.P)

    def mean(self, s: Cells) -> tuple:
        """(<A>, <e>): what the cells hold, per droplet volume."""
        return tuple(float(m) for m in s.mass())

    # -- the march -------------------------------------------------------------------------------
    def step(self, s: Cells, dt: float, J=None) -> tuple[np.ndarray, float]:
        """One step: Dormand-Prince 5(4), or with ``J`` (stiff cells: the Jacobian at the
        state, :meth:`jacobian`) the L-stable Rosenbrock triple."""
        y = np.concatenate([s.x, s.a, s.b])
        if J is None:
            return laws.dp54(y, dt, self.rtol, s.inverted, self.P)
        return laws.rosenbrock23(y, dt, self.rtol, s.inverted, self.P, *J)

    def stiff(self, s: Cells, dt: float) -> tuple[bool, tuple | None]:
        """(whether an explicit step of ``dt`` (at most a birth period) is beyond its stability,
        the Jacobian at the state for the stiff step, else None): the cells' fastest own rate
        (the largest modulus of their Jacobian blocks' eigenvalues) times it above STIFF (dense
        elastic material relaxes at ~ alpha e A^nu). The eigenvalues are computed only for the
        blocks whose row-sum norm scaled by the cell's own values (||D^-1 J D||_inf, D = |y|: a
        bound of the spectral radius for any such D) could pass STIFF: the same answer at a
        fraction of the cost (eigvals of every block at every birth was ~45 % of a march)."""
        J = self.jacobian(s, np.concatenate([s.x, s.a, s.b]))
        if not np.all(np.isfinite(J[0])):
            return True, J
        h = min(dt, self.period)
        could = rate_bounds(J[0], s.x, s.a, s.b) * h > STIFF
        if not could.any():
            return False, None
        fastest = float(np.max(np.abs(np.linalg.eigvals(J[0][could]))))
        stiff = fastest * h > STIFF
        return stiff, J if stiff else None

    def advance(self, s: Cells, T: float, observe=None, dt0: float = 1e-4, max_steps: int = 5_000_000) -> tuple:
        """March ``s`` to T (in place). Steps land on the birth times k * period;
        ``observe(s)`` is called there and may return a reason to stop. Whether the cells
        are stiff is asked at each birth. Returns (reason, blow-up facts or None): 'T',
        'blow-up', an observer's reason, 'step_underflow' or 'max_steps' (steps, or cells
        stepped beyond WORK_CELLS a step on average)."""
        dt, period = dt0, self.period
        k = int(np.floor(s.t / period + 1e-9)) + 1
        stiff, J = self.stiff(s, dt)
        work = 0  # cells stepped (with the rejected steps'): a march that packs cells ends at its budget
        for _ in range(max_steps):
            if s.t >= T * (1 - 1e-14):
                return "T", None
            work += len(s.x)
            if work > WORK_CELLS * max_steps:
                break
            target = min(k * period, T)
            dt = min(dt, target - s.t, self._approach(s))
            if stiff and J is None:
                J = self.jacobian(s, np.concatenate([s.x, s.a, s.b]))
            y, err = self.step(s, dt, J)
            n = len(s.x)
            inv = s.inverted.copy()
            inv[-1] = False
            past = inv.any() and np.min(y[n:2 * n][inv]) < 0  # past a blow-up: step short of it
            if past or not np.isfinite(err) or err > 1.0:
                dt = 0.5 * dt if past else retry_step(dt, err)
                if dt < 1e-14 * max(1.0, s.t):
                    return "step_underflow", None
                continue
            s.x, s.a, s.b = y[:n], y[n:2 * n], y[2 * n:]
            landed = target - (s.t + dt) <= 1e-12 * max(1.0, target)
            s.t = target if landed else s.t + dt
            dt = (next_step_order2 if stiff else next_step)(max(dt, 1e-300), err)
            J = None
            j, u_min = lowest(s)
            if j is not None:
                s.growth.append((s.t, u_min, float(s.a[j])))
            top = self._blow_up(s)
            if top is not None:
                return "blow-up", top
            born = landed and target == k * period
            if born:
                k += 1
                s.close_boundary_cell(self.p.e_b)
                reason = observe(s) if observe is not None else None
                if reason:
                    return reason, None
            self._reshape(s)
            if born:
                stiff, J = self.stiff(s, dt)  # (its Jacobian serves the next stiff step)
        return "max_steps", None

    @staticmethod
    def _approach(s: Cells) -> float:
        """Near a blow-up, a step goes at most half the way to where the smallest 1 / A
        reaches 0 at its latest rate (so the root is approached, not jumped over)."""
        if len(s.growth) < 2:
            return np.inf
        (t0, _, u0), (t1, _, u1) = s.growth[-2:]  # the cell's own u (its parabola's minimum may be 0 first)
        slope = (u1 - u0) / max(t1 - t0, 1e-300)
        return 0.5 * u1 / -slope if slope < 0 and u1 < 0.1 else np.inf

    def _reshape(self, s: Cells):
        """Between steps: forms across INVERT, cells merged where packed, the innermost
        cells inside FLOOR merged."""
        s.set_form()
        self._merge_packed(s)
        while len(s.x) > 3 and s.edges()[1] < FLOOR[self.d]:
            s.merge(0)

    def _merge_packed(self, s: Cells):
        n = len(s.x)
        if n < 5:
            return
        vol, A, e = s.fields()
        W = np.cumsum(vol)
        R = np.maximum(W, 0.0) ** (1.0 / self.d)
        j = np.arange(1, n - 2)  # pairs (j, j + 1): never the innermost, never the boundary cell
        width = R[j + 1] - R[j - 1]
        near = np.ones(len(j), bool)
        for u in (A, e):
            near &= np.abs(u[j] - u[j + 1]) <= MERGE_TOL * np.maximum(np.abs(u[j]), np.abs(u[j + 1]))
        packed = (width < np.minimum(1.0 / self.cells, MERGE_GRADING * R[j])) & near \
            & (A[j] < MERGE_MAX_A) & (A[j + 1] < MERGE_MAX_A)
        if not packed.any():
            return
        da = self.rates(s, s.x, s.a, s.b)[1]
        calm = np.abs(da) / np.maximum(np.abs(s.a), 1e-300) < MERGE_RATE  # not a growing shell
        cand = j[packed & calm[j] & calm[j + 1]]
        for c in cand[::-1][::2]:  # from the outside in, every other pair: no cell twice
            s.merge(int(c))

    def _blow_up(self, s: Cells):
        """The blow-up facts when a dense cell's u is below U_STOP and would reach 0 within
        BLOW_UP_WITHIN: the time (the root of u: t - u_min / (du/dt)), the cell, its R."""
        if not s.growth or s.growth[-1][1] >= U_STOP:
            return None
        j, u_min = lowest(s)
        da = self.rates(s, s.x, s.a, s.b)[1]
        rate = da[j]
        if rate >= 0 or max(u_min, 0.0) / -rate > BLOW_UP_WITHIN:
            return None
        return {"t_star": float(s.t - u_min / rate), "cell": j, "where": "centre" if j == 0 else "shell",
                "R": float(s.centres(self.d)[j]),
                "born": float(s.born[j] + (0.5 * self.period if j else 0.0)),  # the middle of its filling
                "max_A": float(1.0 / min(v for _, _, v in s.growth if v > 0)), "du_dt": float(rate)}


def lowest(s: Cells) -> tuple[int | None, float]:
    """(j, u_min): the dense cell of the smallest u = 1 / A, and the smallest u over the birth
    time: on a shell the parcel that grows fastest is born between cells, so u_min is the
    minimum of the parabola through the three cells around j when they were born one after
    the other (None, inf with no dense cell)."""
    inv = s.inverted.copy()
    inv[-1] = False
    if not inv.any():
        return None, np.inf
    u = np.where(inv, s.a, np.inf)
    j = int(np.argmin(u))
    u_min = float(u[j])
    tau = s.born[max(j - 1, 0):j + 2]
    gaps = np.diff(tau)
    # (born one after the other: across unequal gaps, as where cells merged, the parabola can dip
    # far below every cell, a blow-up of no parcel)
    if 0 < j < len(u) - 1 and inv[j - 1] and inv[j + 1] and np.all(gaps > 0) and gaps.max() < 1.1 * gaps.min():
        a2, a1, a0 = np.polyfit(tau - tau[1], u[j - 1:j + 2], 2)
        if a2 > 0:
            u_min = min(u_min, float(a0 - a1 * a1 / (4.0 * a2)))
    return j, u_min
