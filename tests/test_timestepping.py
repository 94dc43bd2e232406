"""The steady-state loop's certificate and step halving, on stand-in models
whose reported rates are known functions of the step."""

from types import SimpleNamespace

import pytest

from dolfinx_halo.solvers import SolverError
from dolfinx_halo.driver.strategies import PseudoTime
from dolfinx_halo.model.timestep import check_step

pytestmark = pytest.mark.one_process(reason="stand-in models, no MPI")


def pseudo_time(model, dt, **options):
    """The strategy's own loop (no checks of a model's state: there is none)."""
    return PseudoTime(dt=dt, **options).solve(model)


class FakeModel:
    """A residual that falls by ``decay`` per step; a step of length dt
    reports it divided by dt / dt_check (as backward Euler does for a stiff
    residual), and, when ``limit_cycle`` is set, a step longer than 4 dt_check
    does not reduce it at all."""

    def __init__(self, decay=0.9, limit_cycle=False):
        self.time_step = self  # the stand-in steps itself
        self.c = SimpleNamespace(V0=SimpleNamespace(value=1.0), Gamma=SimpleNamespace(value=1.0))
        self.residual, self.decay, self.limit_cycle = 1.0, decay, limit_cycle
        self.steps = []

    def snapshot(self):
        return self.residual

    def restore(self, snapshot):
        self.residual = snapshot
        self.restored = getattr(self, "restored", 0) + 1

    def h_min(self):
        return 0.01

    def max_speed(self):
        return 1.0

    def advance(self, dt):
        self.steps.append(dt)
        if not (self.limit_cycle and dt > 4 * check_step(self)):
            self.residual *= self.decay
        shown = self.residual / max(1.0, dt / check_step(self))
        return shown, shown


def test_large_step_rates_do_not_certify():
    """At dt = 100 dt_check the reported rates fall below tol 100x too early;
    the check step sees the true residual, so the loop goes on (halving dt)
    until the true residual is below tol."""
    model = FakeModel()
    dt_check = check_step(model)
    result = pseudo_time(model, 100 * dt_check, tol=1e-6, T_max=1e6)
    assert result.steady
    assert model.residual < 1e-6
    assert max(result.check_rates) < 1e-6
    assert result.dt < 100 * dt_check
    assert dt_check in model.steps  # the check steps were taken


def test_stalled_rates_halve_the_step():
    """A limit cycle at large dt: the stall test halves dt until it is gone."""
    model = FakeModel(limit_cycle=True)
    dt_check = check_step(model)
    result = pseudo_time(model, 64 * dt_check, tol=1e-6, T_max=1e6)
    assert result.steady
    assert result.dt <= 4 * dt_check


def test_no_time_for_the_check_is_not_steady():
    """Rates below tol on the very last step, with no time left for the check."""
    model = FakeModel(decay=1e-9)
    dt_check = check_step(model)
    result = pseudo_time(model, 100 * dt_check, tol=1e-6, T_max=100 * dt_check)
    assert not result.steady
    assert result.steps == 1


def test_stall_never_lengthens_a_short_step():
    """A stall at a step already shorter than dt_check leaves the step alone."""
    model = FakeModel(decay=1.0)  # never decays: stalls forever
    dt = check_step(model) / 4
    result = pseudo_time(model, dt, tol=1e-6, T_max=1e6, max_steps=1000)
    assert not result.steady
    assert set(model.steps) == {dt}


class BlowsUp(FakeModel):
    """Fails (non-finite values) at any step longer than 8 dt_check."""

    def advance(self, dt):
        if dt > 8 * check_step(self):
            raise SolverError("non-finite values")
        return super().advance(dt)


def test_a_failed_solve_restarts_from_the_start_at_a_quarter_step():
    model = BlowsUp()
    dt_check = check_step(model)
    result = pseudo_time(model, 64 * dt_check, tol=1e-6, T_max=1e6)
    assert result.steady and model.restored == 2  # 64 -> 16 -> 4 dt_check
    assert max(model.steps) <= 8 * dt_check


def test_every_retry_failing_is_diverged():
    model = BlowsUp()
    result = pseudo_time(model, 1e4 * check_step(model), tol=1e-6, T_max=1e6, retries=2)
    assert result.status == "diverged" and "non-finite" in result.message


class ResidualModel(FakeModel):
    """A steady residual ``ratio`` times the true rate (the ratio grows with a mesh's cells)."""

    def __init__(self, ratio):
        super().__init__()
        self.ratio = ratio

    def steady_system(self):
        return SimpleNamespace(relative_residual=lambda: self.ratio * self.residual)


def test_a_case_search_tightens_its_rates_until_the_steady_residual_passes():
    """Rates certified at 1e-6 with a residual 20x larger (2e-5 > 1e-5): the rate
    tolerance is quartered until the residual is below the limit (once: rates to 2.5e-7,
    residual 5e-6), and said so; a search without the limit stops at the rates."""
    model = ResidualModel(20.0)
    result = pseudo_time(model, check_step(model), tol=1e-6, T_max=1e6, steady_residual=1e-5)
    assert result.steady and model.ratio * model.residual <= 1e-5
    assert "steady residual" in result.message and "rates to 2.5e-07" in result.message
    plain = ResidualModel(20.0)
    assert pseudo_time(plain, check_step(plain), tol=1e-6, T_max=1e6).steady
    assert plain.ratio * plain.residual > 1e-5
    # never more than TIGHTENINGS quarterings: a residual 1e6 times the rates stays above the limit
    hopeless = ResidualModel(1e6)
    result = pseudo_time(hopeless, check_step(hopeless), tol=1e-6, T_max=1e6, steady_residual=1e-5)
    assert result.steady and result.message.count("rates to") == 3
