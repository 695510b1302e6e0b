"""Faults inside the closed loop: solvers failing or returning NaN, a ROM that blows up.

- a planner that raises, reports failure, or claims success with NaN inputs at a step: the loop
  applies the previous plan shifted by one step (hold, u = 0, when there is none), counts the
  step in solver_failures and goes on to the end;
- an unstable ROM (growing linear part, strong quadratic term): its guard scales states back
  onto the bound or resets non-finite ones, so the planner (which asserts it) only ever sees
  finite, bounded forecasts, and the run reports rom_blowups > 0.
"""

from __future__ import annotations

import numpy as np
import pytest

from helpers.models import KnownROM, ScriptedPlanner, dataset_from_basis, rotating_rom
from romexp.data.contract import FlowData
from romexp.estimators import EKFEstimator, OpenLoopEstimator
from romexp.interfaces import PlanResult
from romexp.metrics import compute_metrics
from romexp.sim import Scenario, run_closed_loop


class NaNSuccessPlanner(ScriptedPlanner):
    """Claims success but returns NaN inputs on chosen calls (a solver that diverged quietly)."""

    def __init__(self, nan_on=(), **kw):
        super().__init__(**kw)
        self.nan_on = set(nan_on)

    def plan(self, x0, t, coeffs):
        res = super().plan(x0, t, coeffs)
        if self.calls - 1 in self.nan_on:
            return PlanResult(u=np.full_like(res.u, np.nan), x=res.x, success=True)
        return res


class FiniteCoeffsPlanner(ScriptedPlanner):
    """Checks every forecast it is given: finite, and the ROM's steps (rows 1..N; row 0 is the
    estimate) within the model's bound. Violations are recorded (the loop would swallow a raise)."""

    def __init__(self, bound, **kw):
        super().__init__(**kw)
        self.bound, self.max_norm, self.violations = bound, 0.0, []

    def plan(self, x0, t, coeffs):
        norm = float(np.linalg.norm(coeffs[1:], axis=1).max())
        if not np.all(np.isfinite(coeffs)) or norm > self.bound * (1 + 1e-9):
            self.violations.append((t, norm))
        self.max_norm = max(self.max_norm, norm)
        return super().plan(x0, t, coeffs)


def _setup(basis, hours=2.0):
    model = rotating_rom(basis)
    ds = dataset_from_basis(basis, model.forecast(np.sqrt(basis.energies), 3600.0, 5))
    sc = Scenario(duration_h=hours, dt_min=10.0, start_km=(0.0, 0.0), start_alt_km=20.0, n_sensors=3)
    return model, FlowData(ds, ds), sc


def test_first_step_failure_holds_then_nan_success_falls_back(basis):
    model, data, sc = _setup(basis)
    planner = NaNSuccessPlanner(u=0.3, fail_on={0}, nan_on={4, 5}, raise_on={9})
    res = run_closed_loop(data, model, EKFEstimator(), planner, sc)
    m = compute_metrics(res)
    assert m["solver_failures"] == 4 and m["n_steps"] == 12
    np.testing.assert_array_equal(np.flatnonzero(~res.success), [0, 4, 5, 9])
    assert res.u[0] == 0.0  # no previous plan: hold
    np.testing.assert_allclose(res.u[1:4], 0.3)  # the planner's own first inputs
    np.testing.assert_allclose(res.u[4:6], [0.31, 0.32])  # step 3's plan, shifted once, twice
    np.testing.assert_allclose(res.u[9], 0.31)  # step 8's plan, shifted
    np.testing.assert_allclose(res.u[10:], 0.3)  # back to the planner
    assert all(np.all(np.isfinite(p)) for p in res.plans)
    assert np.all(np.isfinite(res.x)) and np.isfinite(m["d_f_km"])


def test_every_plan_failing_holds_the_altitude(basis):
    model, data, sc = _setup(basis, hours=1.0)
    res = run_closed_loop(data, model, EKFEstimator(), ScriptedPlanner(fail_on=set(range(100))), sc)
    assert compute_metrics(res)["solver_failures"] == 6
    np.testing.assert_array_equal(res.u, 0.0)
    np.testing.assert_allclose(res.x[:, 2], 20e3)


@pytest.mark.parametrize("estimator", [EKFEstimator, OpenLoopEstimator])
def test_blowing_up_rom_never_feeds_nan_to_the_planner(basis, estimator):
    r = basis.n_modes
    truth = rotating_rom(basis)
    ds = dataset_from_basis(basis, truth.forecast(np.sqrt(basis.energies), 3600.0, 5))
    rng = np.random.default_rng(0)
    # e-folding in 10 min and a strong quadratic term: finite-time blow-up within one step from
    # moderate states, overflow to inf/NaN inside the RK4 stages from large ones
    L = np.eye(r) / 600.0
    Q = 1e-1 * rng.standard_normal((r, r, r))
    model = KnownROM(basis, b=0.5 * np.ones(r) / 600.0, L=L, Q=Q)
    planner = FiniteCoeffsPlanner(model.bound_)
    sc = Scenario(duration_h=2.0, dt_min=10.0, start_km=(0.0, 0.0), start_alt_km=20.0, n_sensors=3)
    with np.errstate(all="ignore"):
        res = run_closed_loop(FlowData(ds, ds), model, estimator(), planner, sc)
    m = compute_metrics(res)
    assert planner.violations == []  # finite, bounded forecasts only ...
    assert planner.max_norm > 0.5 * model.bound_  # ... pushed to the bound ...
    assert m["solver_failures"] == 0 and planner.calls == m["n_steps"] == 12  # ... and planned on
    assert m["rom_blowups"] > 0 and m["rom_blowups"] == model.n_blowups_
    assert np.all(np.isfinite(res.a_hat)) and np.all(np.isfinite(res.x)) and np.isfinite(m["field_rmse_mps"])
