import numpy as np
import pytest

from helpers.models import KnownROM, ScriptedPlanner, dataset_from_basis, rotating_rom
from romexp.data.contract import FlowData
from romexp.estimators import EKFEstimator, OracleEstimator
from romexp.metrics import compute_metrics
from romexp.sim import Scenario, run_closed_loop
from romexp.sim.scenario import ScenarioError
from romexp.sim.truth import TrueWind


def _uniform_basis(basis, u=10.0, v=-5.0):
    basis.mean[0] = u
    basis.mean[1] = v
    return basis


def test_truth_interpolation_is_exact_for_linear_fields(basis):
    g = basis.grid
    a = np.array([[0.0] * basis.n_modes, [1.0] * basis.n_modes])
    ds = dataset_from_basis(basis, a)
    Z, Y, X = np.meshgrid(g.z, g.y, g.x, indexing="ij")
    ds["u"].values[:] = np.stack([2e-5 * X + 3e-5 * Y - 1e-3 * Z, 1e-5 * X + 7.0])
    tw = TrueWind(ds, ("u", "v"))
    p = np.array([[1.234e5, -2.2e5, 21_345.0], [-3e5, 4e5, 16_100.0]])
    s = 0.3
    expect = (1 - s) * (2e-5 * p[:, 0] + 3e-5 * p[:, 1] - 1e-3 * p[:, 2]) + s * (1e-5 * p[:, 0] + 7.0)
    np.testing.assert_allclose(tw.at(p, s * 3600.0)[:, 0], expect, rtol=1e-12)


def test_uniform_wind_hold_gives_analytic_drift_and_metrics(basis):
    basis = _uniform_basis(basis)
    n = basis.n_modes
    a = np.zeros((6, n))
    ds = dataset_from_basis(basis, a)
    model = KnownROM(basis, np.zeros(n), np.zeros((n, n)), np.zeros((n, n, n)))
    sc = Scenario(
        duration_h=2.0,
        dt_min=10.0,
        start_km=(-60.0, 20.0),
        start_alt_km=20.0,
        radius_km=50.0,
        n_sensors=3,
        noise_mps=0.0,
    )
    res = run_closed_loop(FlowData(ds, ds), model, OracleEstimator(), ScriptedPlanner(), sc)
    t = res.t
    np.testing.assert_allclose(res.x[:, 0], -60e3 + 10.0 * t, atol=1e-6)
    np.testing.assert_allclose(res.x[:, 1], 20e3 - 5.0 * t, atol=1e-6)
    np.testing.assert_allclose(res.x[:, 2], 20e3)
    m = compute_metrics(res)
    d = np.hypot(-60e3 + 10.0 * t, 20e3 - 5.0 * t)
    assert m["d_f_km"] == pytest.approx(d[-1] / 1e3, rel=1e-9)
    assert m["twr50"] == pytest.approx(np.mean(d[1:] <= 50e3))
    assert m["mean_dist_km"] == pytest.approx(np.mean(d[1:]) / 1e3)
    assert m["u_rms_mps"] == 0.0
    assert m["gamma_bar"] == pytest.approx(1.0)
    assert m["field_rmse_mps"] == pytest.approx(0.0, abs=1e-9)
    assert m["solver_failures"] == 0


def test_applied_input_moves_altitude_and_respects_bounds(basis):
    basis = _uniform_basis(basis)
    n = basis.n_modes
    ds = dataset_from_basis(basis, np.zeros((6, n)))
    model = KnownROM(basis, np.zeros(n), np.zeros((n, n)), np.zeros((n, n, n)))
    sc = Scenario(
        duration_h=3.0,
        dt_min=10.0,
        start_km=(0.0, 0.0),
        start_alt_km=20.0,
        u_max_mps=1.0,
        alt_max_km=28.0,
        n_sensors=2,
        noise_mps=0.1,
    )
    res = run_closed_loop(FlowData(ds, ds), model, EKFEstimator(), ScriptedPlanner(u=5.0), sc)
    np.testing.assert_allclose(res.u, 1.0)  # clipped to u_max
    z = res.x[:, 2]
    np.testing.assert_allclose(z, np.minimum(20e3 + 1.0 * res.t, 28e3), atol=1e-6)


def test_failures_fall_back_to_shifted_plan_and_are_counted(basis):
    model = rotating_rom(basis)
    a = model.forecast(np.sqrt(basis.energies), 3600.0, 5)
    ds = dataset_from_basis(basis, a)
    sc = Scenario(duration_h=2.0, dt_min=10.0, start_km=(0.0, 0.0), start_alt_km=20.0, n_sensors=3)
    planner = ScriptedPlanner(u=0.2, fail_on={1, 2}, raise_on={5})
    res = run_closed_loop(FlowData(ds, ds), model, EKFEstimator(), planner, sc)
    m = compute_metrics(res)
    assert m["solver_failures"] == 3
    # step 1 falls back to step 0's plan shifted (0.21), step 2 to that shifted again (0.22)
    np.testing.assert_allclose(res.u[:3], [0.2, 0.21, 0.22])
    np.testing.assert_allclose(res.u[5], res.u[4] + 0.01)
    assert np.all(np.isfinite(res.x))


def test_same_seed_same_numbers_other_seed_other_noise(basis):
    model = rotating_rom(basis)
    a = model.forecast(np.sqrt(basis.energies), 3600.0, 5)
    ds = dataset_from_basis(basis, a)
    sc = Scenario(duration_h=1.0, dt_min=10.0, start_km=(0.0, 0.0), start_alt_km=20.0, n_sensors=3)
    runs = [run_closed_loop(FlowData(ds, ds), model, EKFEstimator(), ScriptedPlanner(), sc, seed=s) for s in (1, 1, 2)]
    np.testing.assert_array_equal(runs[0].a_hat, runs[1].a_hat)
    assert not np.allclose(runs[0].a_hat, runs[2].a_hat)


def test_scenario_rejects_bad_values(grid):
    with pytest.raises(ScenarioError, match="dt_min"):
        Scenario(dt_min=0)
    with pytest.raises(ScenarioError, match="u_max_mps"):
        Scenario(u_max_mps=-1)
    with pytest.raises(ScenarioError, match="duration_h"):
        Scenario(duration_h=1.05, dt_min=10)
    with pytest.raises(ScenarioError, match="start_km"):
        Scenario(start_km=(900.0, 0.0)).check_domain(grid)
    with pytest.raises(ScenarioError, match="alt_max_km"):
        Scenario(alt_max_km=40.0).check_domain(grid)
    with pytest.raises(ScenarioError, match="sensors_km"):
        Scenario(sensors_km=[[0, 0, 50]]).check_domain(grid)
    with pytest.raises(ScenarioError, match="radius_km"):
        Scenario(radius_km=600).check_domain(grid)


def test_default_sensor_layout_inside_and_distinct(grid):
    pos = Scenario(n_sensors=7).sensor_positions(grid)
    assert pos.shape == (7, 3)
    assert np.all(grid.contains(pos))
    assert len({tuple(p) for p in np.round(pos)}) == 7


def _three_component_case(grid):
    from helpers.models import smooth_orthonormal_basis

    basis = smooth_orthonormal_basis(grid, r=5, seed=3, components=("u", "v", "w"))
    basis.mean[2] = 0.05 * basis.mean[0]
    model = rotating_rom(basis)
    a = model.forecast(np.sqrt(basis.energies), 3600.0, 6)
    ds = dataset_from_basis(basis, a)
    # truth off the basis: the field RMSE and the projection are not trivially 0
    rng = np.random.default_rng(5)
    for c in ("u", "v", "w"):
        ds[c].values[:] = ds[c].values + 0.7 * rng.standard_normal(ds[c].shape)
    return basis, model, ds


@pytest.mark.parametrize("agent_is_sensor, vertical, n_sensors", [(True, False, 4), (False, True, 4), (True, False, 0)])
def test_tabulated_truth_equals_the_direct_reference(grid, agent_is_sensor, vertical, n_sensors):
    """The fast loop (tables per snapshot, RMSE from coefficients) reproduces the direct one."""
    _basis, model, ds = _three_component_case(grid)
    # dt = 20 min: sampling instants fall between the hourly snapshots and on them
    sc = Scenario(
        duration_h=5.0,
        dt_min=20.0,
        start_km=(-100.0, 50.0),
        start_alt_km=21.0,
        n_sensors=n_sensors,
        agent_is_sensor=agent_is_sensor,
        advect_vertical=vertical,
        noise_mps=0.3,
    )
    runs = {}
    for truth in ("direct", "tabulated"):
        runs[truth] = run_closed_loop(
            FlowData(ds, ds), model, EKFEstimator(), ScriptedPlanner(u=0.4), sc, seed=2, truth=truth
        )
    d, f = runs["direct"], runs["tabulated"]
    for name in ("x", "u", "v_true", "v_pred", "a_hat", "a_true", "field_rmse"):
        np.testing.assert_allclose(getattr(f, name), getattr(d, name), rtol=1e-9, atol=1e-9, err_msg=name)
    assert np.all(d.field_rmse > 0.1)
    with pytest.raises(ValueError, match="truth"):
        run_closed_loop(FlowData(ds, ds), model, EKFEstimator(), ScriptedPlanner(), sc, truth="fast")


def test_field_rmse_from_coefficients_is_exact(grid):
    from romexp.sim.backends import TabulatedTruth, horizontal_rmse

    basis, _model, ds = _three_component_case(grid)
    wind = TrueWind(ds, basis.components)
    tab = TabulatedTruth(wind, basis, np.zeros((0, 3)), True)
    rng = np.random.default_rng(0)
    for t in (0.0, 1800.0, 3600.0, 4000.0, 5 * 3600.0, 9e9):
        a = 3.0 * rng.standard_normal(basis.n_modes)
        assert tab.rmse(a, t) == pytest.approx(horizontal_rmse(basis, a, wind.field(t)), rel=1e-10)
        np.testing.assert_allclose(tab.coeffs(t), basis.project(wind.field(t)), rtol=1e-10, atol=1e-12)
    p = np.array([[1.3e5, -2.1e5, 19.2e3], [6e5, 0.0, 40e3]])  # inside, and outside (clamped)
    for q in p:
        np.testing.assert_allclose(tab.truth3(q, 2000.0), wind.velocity3(q[None], 2000.0)[0], rtol=1e-12)
