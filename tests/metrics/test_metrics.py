import numpy as np
import pytest

from romexp.metrics import REQUIRED_KEYS, compute_metrics, format_table
from romexp.sim.loop import ClosedLoopResult


def _result(v_true, v_pred, u, x):
    K = len(u)
    return ClosedLoopResult(
        t=np.arange(K + 1) * 600.0,
        x=np.asarray(x, float),
        u=np.asarray(u, float),
        v_true=np.asarray(v_true, float),
        v_pred=np.asarray(v_pred, float),
        field_rmse=np.linspace(1, 2, K),
        solve_time=np.array([0.001, 0.002, 0.010, 0.003]),
        success=np.array([True, False, True, True]),
        in_domain=np.ones(K + 1, bool),
        a_hat=np.zeros((K, 1)),
        a_true=np.zeros((K, 1)),
        target=np.zeros(2),
        radius=50e3,
        u_max=1.0,
        wall_time_s=1.5,
    )


def test_metrics_by_hand():
    x = [[100e3, 0, 2e4], [60e3, 0, 2e4], [40e3, 30e3, 2e4], [0, 49e3, 2e4], [0, 0, 2e4]]
    v_true = [[10, 0, 0], [0, 10, 0], [10, 0, 0], [3, 4, 0]]
    v_pred = [[10, 0, 0], [10, 0, 0], [-10, 0, 0], [3, 4, 0]]
    u = [0.0, 1.0, -1.0, 0.5]
    m = compute_metrics(_result(v_true, v_pred, u, x))
    assert set(REQUIRED_KEYS) <= set(m)
    assert m["d_f_km"] == 0.0
    # distances after each step: 60, 50, 49, 0 km -> 3 of 4 within 50 km
    assert m["twr50"] == 0.75
    assert m["mean_dist_km"] == pytest.approx((60 + 50 + 49 + 0) / 4)
    assert m["u_rms_mps"] == pytest.approx(np.sqrt((0 + 1 + 1 + 0.25) / 4))
    # cos: 1; xdot=(0,10,1) vs (10,0,0) -> 0; xdot=(10,0,-1) vs (-10,0,0) -> -10/sqrt(101); (3,4,.5)·(3,4,0)
    c3 = -10 / np.sqrt(101)
    c4 = 25 / (np.sqrt(25.25) * 5)
    assert m["gamma_bar"] == pytest.approx((1 + 0 + c3 + c4) / 4)
    assert m["solve_p50_ms"] == pytest.approx(2.5)
    assert m["solver_failures"] == 1
    assert m["field_rmse_mps"] == pytest.approx(1.5)
    assert "twr50" in format_table(m)


def test_closed_loop_cost_by_hand():
    from romexp.metrics import closed_loop_cost

    x = [[100e3, 0, 2e4], [60e3, 0, 2e4], [40e3, 30e3, 2e4], [0, 49e3, 2e4], [0, 0, 2e4]]
    u = [0.0, 1.0, -1.0, 0.5]
    res = _result(np.zeros((4, 3)), np.zeros((4, 3)), u, x)
    # states after each step: 60, 50, 49, 0 km; L = 100 km; w_u (u/u_max)^2 with w_u = 0.05
    d2 = np.array([0.36, 0.25, 0.49**2, 0.0])
    expect = np.mean(d2 + 0.05 * np.array([0.0, 1.0, 1.0, 0.25]))
    assert closed_loop_cost(res) == pytest.approx(expect)
    assert compute_metrics(res)["j_cl"] == pytest.approx(expect)
    assert closed_loop_cost(res, w_p=2.0, w_u=0.0, length_scale_km=50.0) == pytest.approx(np.mean(2 * 4 * d2))


def test_j_cl_takes_the_runs_planner_weights():
    x = [[100e3, 0, 2e4], [60e3, 0, 2e4], [40e3, 30e3, 2e4], [0, 49e3, 2e4], [0, 0, 2e4]]
    u = [0.0, 1.0, -1.0, 0.5]
    res = _result(np.zeros((4, 3)), np.zeros((4, 3)), u, x)
    d2 = np.array([0.36, 0.25, 0.49**2, 0.0])
    res.cost_weights = {"w_p": 2.0, "w_u": 0.5, "length_scale_km": 50.0}
    expect = np.mean(2.0 * 4 * d2 + 0.5 * np.array([0.0, 1.0, 1.0, 0.25]))
    assert compute_metrics(res)["j_cl"] == pytest.approx(expect)


def test_gamma_bar_ignores_the_vertical_wind_unless_it_moves_the_agent():
    x = [[0, 0, 2e4]] * 5
    v_true = [[10, 0, 5], [10, 0, 5], [10, 0, 5], [10, 0, 5]]  # strong true w ...
    v_pred = [[10, 0, -5], [10, 0, -5], [10, 0, -5], [10, 0, -5]]  # ... predicted the other way
    u = [0.0, 0.0, 0.0, 0.0]
    res = _result(v_true, v_pred, u, x)
    assert compute_metrics(res)["gamma_bar"] == pytest.approx(1.0)  # w moves nothing: aligned
    res.vertical_advection = True
    assert compute_metrics(res)["gamma_bar"] == pytest.approx((100 - 25) / 125)


def test_closed_loop_records_the_planner_weights(basis):
    import xarray as xr

    from helpers.models import rotating_rom
    from romexp.data.contract import FlowData
    from romexp.estimators import EKFEstimator
    from romexp.planners import CostSettings, HoldPlanner
    from romexp.sim import Scenario, run_closed_loop
    from romexp.sim.truth import TrueWind  # noqa: F401  (the loop's truth)

    model = rotating_rom(basis)
    g = basis.grid
    t = np.arange(4) * 3600.0
    fields = basis.reconstruct(np.zeros((4, basis.n_modes)))
    ds = xr.Dataset(
        {c: (("time", "z", "y", "x"), fields[:, i]) for i, c in enumerate(basis.components)},
        coords={"time": t, "z": g.z, "y": g.y, "x": g.x},
    )
    planner = HoldPlanner(horizon_h=0.5)
    planner.cost = CostSettings(w_p=3.0, w_u=0.0, length_scale_km=10.0)  # as an optimising planner's
    sc = Scenario(duration_h=1.0, dt_min=10.0, start_km=[20.0, 0.0], start_alt_km=20.0, n_sensors=1)
    res = run_closed_loop(FlowData(ds, ds), model, EKFEstimator(), planner, sc)
    assert res.cost_weights == {"w_p": 3.0, "w_u": 0.0, "length_scale_km": 10.0}
