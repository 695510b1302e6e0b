"""The closed loop with a forecast: error-side estimation, true-wind agent, planning basis."""

from __future__ import annotations

import numpy as np
import pytest

from helpers.forecast_case import forecast_dataset, perfect
from helpers.models import ScriptedPlanner
from romexp.data.contract import DatasetError, FlowData, error_dataset, forecast_fields, stack_velocity
from romexp.estimators import EKFEstimator
from romexp.estimators.oracle import OracleEstimator
from romexp.rom.anchored import ForecastAnchored
from romexp.rom.ar1 import DampedPersistence
from romexp.rom.persistence import Persistence
from romexp.sim import Scenario, run_closed_loop
from romexp.sim.backends import horizontal_rmse
from romexp.sim.truth import TrueWind


class RecordingPlanner(ScriptedPlanner):
    def plan(self, x0, t, coeffs):
        self.seen = getattr(self, "seen", []) + [(t, np.array(coeffs))]
        return super().plan(x0, t, coeffs)


def _scenario(**kw):
    base = dict(duration_h=4.0, dt_min=20.0, start_km=(-100.0, 50.0), start_alt_km=21.0, n_sensors=4, noise_mps=0.3)
    return Scenario(**{**base, **kw})


@pytest.fixture
def case(grid):
    train = forecast_dataset(grid, n=24, seed=1)
    test = forecast_dataset(grid, n=8, seed=2, noise=0.2)
    model = ForecastAnchored(DampedPersistence(n_modes=3)).fit(train)
    return train, test, model


@pytest.mark.parametrize("agent_is_sensor", [True, False])
def test_tabulated_equals_direct_with_a_forecast(case, agent_is_sensor):
    train, test, model = case
    sc = _scenario(agent_is_sensor=agent_is_sensor)
    runs = {
        tr: run_closed_loop(FlowData(train, test), model, EKFEstimator(), ScriptedPlanner(u=0.4), sc, seed=2, truth=tr)
        for tr in ("direct", "tabulated")
    }
    d, f = runs["direct"], runs["tabulated"]
    for name in ("x", "u", "v_true", "v_pred", "a_hat", "a_true", "field_rmse"):
        np.testing.assert_allclose(getattr(f, name), getattr(d, name), rtol=1e-9, atol=1e-9, err_msg=name)
    # the agent moved in the TRUE wind, the RMSE is truth vs forecast + ebar + Phi a_hat
    truth, fc = TrueWind(test, ("u", "v")), TrueWind(test, ("u", "v"), forecast=True)
    for k in (0, 4, 11):
        t = d.t[k]
        np.testing.assert_allclose(d.v_true[k, :2], truth.at(d.x[k][None], t)[0], rtol=1e-12)
        est = fc.field(t) + model.basis_.reconstruct(d.a_hat[k])
        ref = horizontal_rmse(model.basis_, np.zeros(model.basis_.n_modes), truth.field(t) - est + model.basis_.mean)
        assert d.field_rmse[k] == pytest.approx(ref, rel=1e-9)
        vp = (
            fc.at(d.x[k][None], t)[0]
            + model.basis_.horizontal_at(d.x[k][None])[0][0]
            + model.basis_.horizontal_at(d.x[k][None])[1][0] @ d.a_hat[k]
        )
        np.testing.assert_allclose(d.v_pred[k, :2], vp, rtol=1e-10)
    assert np.all(d.field_rmse > 0.05)


def test_planner_sees_forecast_plus_error_forecast(case):
    train, test, model = case
    planner = RecordingPlanner(horizon_h=2.0)
    sc = _scenario(duration_h=2.0)
    res = run_closed_loop(FlowData(train, test), model, OracleEstimator(), planner, sc)
    ctx = planner.ctx
    assert ctx.t0 == 0.0 and ctx.basis.n_modes == model.planning_basis(test).basis.n_modes
    fc = TrueWind(test, ("u", "v"), forecast=True)
    for k, (t, coeffs) in enumerate(planner.seen):
        assert t == pytest.approx(res.t[k])
        a = model.forecast(res.a_hat[k], sc.dt, ctx.n_steps)
        for i in range(ctx.n_steps + 1):
            want = fc.field(t + i * sc.dt) + model.basis_.reconstruct(a[i])
            np.testing.assert_allclose(ctx.basis.reconstruct(coeffs[i]), want, atol=2e-3)
    # the oracle estimate is the projection of the true error
    err = TrueWind(error_dataset(test), ("u", "v"))
    np.testing.assert_allclose(res.a_true[3], model.basis_.project(err.field(res.t[3])), atol=1e-10)


def test_forecast_only_model_needs_no_estimator(case):
    train, test, _ = case

    class Exploding:
        uses_truth = False

        def reset(self, *a):
            raise AssertionError("called")

        def step(self, obs):
            raise AssertionError("called")

    model = ForecastAnchored(None).fit(train)
    res = run_closed_loop(FlowData(train, test), model, Exploding(), ScriptedPlanner(u=0.2), _scenario())
    assert res.a_hat.shape == (12, 0)
    truth, fc = TrueWind(test, ("u", "v")), TrueWind(test, ("u", "v"), forecast=True)
    e = truth.field(res.t[5]) - fc.field(res.t[5])
    w = model.basis_.grid.cell_volume / model.basis_.grid.volume
    assert res.field_rmse[5] == pytest.approx(np.sqrt(np.sum(w * (e[0] ** 2 + e[1] ** 2)) / 2), rel=1e-9)


def test_perfect_forecast_estimate_stays_zero_and_plans_in_the_truth(grid):
    from romexp.planners import SQPPlanner

    train = forecast_dataset(grid, n=24, seed=1, symmetric=True)  # ebar = 0 exactly
    test = perfect(forecast_dataset(grid, n=8, seed=2))
    model = ForecastAnchored(DampedPersistence(n_modes=3), planning_tol_mps=1e-9).fit(train)
    assert np.max(np.abs(model.basis_.mean)) < 1e-12
    sc = _scenario(duration_h=2.0, noise_mps=0.0)
    data = FlowData(train, test)
    res = run_closed_loop(data, model, EKFEstimator(covariance="diagonal"), SQPPlanner(horizon_h=1.0), sc)
    ref = run_closed_loop(data, model, EKFEstimator(covariance="diagonal"), SQPPlanner(horizon_h=1.0, wind="truth"), sc)
    assert np.max(np.abs(res.a_hat)) < 1e-9
    assert np.max(res.field_rmse) < 1e-9
    np.testing.assert_allclose(res.u, ref.u, atol=1e-4)
    np.testing.assert_allclose(res.x, ref.x, atol=1.0)  # m, after 2 h of drift at ~10 m/s
    np.testing.assert_allclose(res.v_pred, res.v_true, atol=1e-8)


def test_non_anchored_model_ignores_the_forecast(case):
    train, test, _ = case
    plain = [d.drop_vars(["forecast_u", "forecast_v", "forecast_issue"]) for d in (train, test)]
    runs = []
    for tr, te in ((train, test), plain):
        model = Persistence(n_modes=3).fit(tr)
        runs.append(
            run_closed_loop(FlowData(tr, te), model, EKFEstimator(), ScriptedPlanner(u=0.1), _scenario(), seed=1)
        )
    for name in ("x", "a_hat", "field_rmse", "v_pred"):
        np.testing.assert_array_equal(getattr(runs[0], name), getattr(runs[1], name))


def test_anchored_model_without_forecast_fails_with_one_clear_line(case):
    train, test, model = case

    class Spy(DampedPersistence):
        def fit(self, train):
            raise AssertionError("fit must not run")

    plain = train.drop_vars(["forecast_u", "forecast_v"])
    with pytest.raises(DatasetError, match=r"^training dataset: has no forecast .*data.forecast=true") as e:
        ForecastAnchored(Spy(n_modes=3)).fit(plain)
    assert "\n" not in str(e.value)
    with pytest.raises(DatasetError, match=r"^test span: has no forecast"):
        run_closed_loop(
            FlowData(train, test.drop_vars(["forecast_u", "forecast_v"])),
            model,
            EKFEstimator(),
            ScriptedPlanner(),
            _scenario(),
        )


def test_planning_basis_reproduces_the_forecast(case):
    train, test, _ = case
    model = ForecastAnchored(None, planning_tol_mps=1e-6).fit(train)
    pb = model.planning_basis(test)
    F = forecast_fields(test, ("u", "v"))
    t = test["time"].values
    np.testing.assert_allclose(pb.basis.reconstruct(pb.forecast_coeffs(t)), F, atol=1e-6)
    mid = 0.5 * (t[2] + t[3])
    np.testing.assert_allclose(pb.basis.reconstruct(pb.forecast_coeffs([mid])[0]), 0.5 * (F[2] + F[3]), atol=1e-6)
    assert pb.max_error_mps <= 1e-6
    coarse = ForecastAnchored(None, planning_tol_mps=0.5).fit(train).planning_basis(test)
    assert coarse.n_forecast_modes < pb.n_forecast_modes
    assert np.max(np.abs(coarse.basis.reconstruct(coarse.c) - F)) <= 0.5
    assert stack_velocity(test).shape == F.shape


def test_planning_basis_is_built_once_per_content_and_handed_out_as_a_copy(case):
    from romexp.rom import planning_basis as pbm

    _train, test, model = case
    pbm._BUILT.clear()
    first = model.planning_basis(test)
    again = model.planning_basis(test.copy(deep=True))  # equal content, other objects: remembered
    assert len(pbm._BUILT) == 1 and again is not first
    assert not np.shares_memory(again.basis.modes, first.basis.modes)
    for a, b in ((first.basis.modes, again.basis.modes), (first.basis.mean, again.basis.mean), (first.c, again.c)):
        np.testing.assert_array_equal(a, b)
    again.basis.modes[...] = 0.0  # a job that changes its copy leaves the next job's alone
    third = model.planning_basis(test)
    np.testing.assert_array_equal(third.basis.modes, first.basis.modes)
    pbm._BUILT.clear()
    direct = model.planning_basis(test)  # built anew: the same numbers as the remembered one
    np.testing.assert_array_equal(direct.basis.modes, first.basis.modes)
    moved = test.assign(forecast_u=test["forecast_u"] + 0.1)  # another forecast: built anew
    other = model.planning_basis(moved)
    assert len(pbm._BUILT) == 2 and not np.array_equal(other.basis.mean, first.basis.mean)
