import numpy as np
import pytest

from helpers.models import rotating_rom
from romexp.estimators import EKFEstimator, OpenLoopEstimator, OracleEstimator
from romexp.estimators.noise import initial_covariance
from romexp.interfaces import Observation


def _sensors(grid, n, seed=3):
    rng = np.random.default_rng(seed)
    lo = np.array([grid.x[0], grid.y[0], grid.z[0]])
    hi = np.array([grid.x[-1], grid.y[-1], grid.z[-1]])
    return lo + (hi - lo) * rng.uniform(0.1, 0.9, size=(n, 3))


def _truth_run(model, a0, dt, n):
    return model.forecast(a0, dt, n)


def test_ekf_converges_from_wrong_guess(basis):
    """Two fixed sensors (4 measurements for 6 modes): only the dynamics make the state
    observable, so convergence proves that predict (f_d and its Jacobian) and update work together."""
    model = rotating_rom(basis, period_h=6.0)
    dt, n = 600.0, 150
    rng = np.random.default_rng(0)
    a_true = _truth_run(model, 3.0 * np.sqrt(basis.energies) * rng.standard_normal(basis.n_modes), dt, n)
    pos = _sensors(basis.grid, 2)
    _ybar, C = basis.measurement_matrix(pos)
    assert np.linalg.matrix_rank(C) < basis.n_modes
    sigma = 0.1
    ekf = EKFEstimator(process_std_frac=0.02, representation_std_mps=0.0)
    ekf.reset(model, np.zeros(basis.n_modes), initial_covariance(basis), dt)
    errs = []
    for k in range(n + 1):
        y = C @ a_true[k] + sigma * rng.standard_normal(C.shape[0])
        a_hat = ekf.step(Observation(t=k * dt, positions=pos, y=y, C=C, noise_std=sigma))
        errs.append(np.linalg.norm(a_hat - a_true[k]))
    e_initial = np.linalg.norm(a_true[0])
    assert errs[0] > 0.3 * e_initial  # one update cannot resolve the unobserved directions
    assert np.mean(errs[-20:]) < 0.05 * e_initial
    assert np.trace(ekf.covariance_) < 0.01 * np.trace(initial_covariance(basis))


def test_ekf_without_dynamics_cannot_converge_on_unobserved_modes(basis):
    """The same setting with the open-loop estimator stays wrong: the test above is not trivial."""
    model = rotating_rom(basis, period_h=6.0)
    a_true = model.forecast(3.0 * np.sqrt(basis.energies), 600.0, 150)
    est = OpenLoopEstimator()
    est.reset(model, np.zeros(basis.n_modes), initial_covariance(basis), 600.0)
    C = np.zeros((2, basis.n_modes))
    errs = [
        np.linalg.norm(est.step(Observation(k * 600.0, np.zeros((1, 3)), np.zeros(2), C, 1.0)) - a_true[k])
        for k in range(151)
    ]
    assert np.mean(errs[-20:]) > 0.3 * np.linalg.norm(a_true[0])


def test_ekf_mobile_sensor_changes_C(basis):
    """With one sensor that moves, C(t) varies; the EKF must still converge (observability over time)."""
    model = rotating_rom(basis, quad=0.0)
    dt, n = 600.0, 120
    rng = np.random.default_rng(4)
    a_true = _truth_run(model, 2.0 * np.sqrt(basis.energies), dt, n)
    g = basis.grid
    ekf = EKFEstimator(process_std_frac=0.02, representation_std_mps=0.0)
    ekf.reset(model, np.zeros(basis.n_modes), initial_covariance(basis), dt)
    errs = []
    for k in range(n + 1):
        s = k / n
        pos = np.array(
            [
                [
                    g.x[0] + (g.x[-1] - g.x[0]) * s,
                    g.y[0] + (g.y[-1] - g.y[0]) * (0.5 + 0.4 * np.sin(7 * s)),
                    g.z[0] + (g.z[-1] - g.z[0]) * (0.5 + 0.45 * np.cos(5 * s)),
                ]
            ]
        )
        _, C = basis.measurement_matrix(pos)
        y = C @ a_true[k] + 0.1 * rng.standard_normal(2)
        errs.append(np.linalg.norm(ekf.step(Observation(k * dt, pos, y, C, 0.1)) - a_true[k]))
    assert np.mean(errs[-10:]) < 0.25 * errs[0]


def test_open_loop_follows_model_forecast(basis):
    model = rotating_rom(basis)
    a0 = np.sqrt(basis.energies)
    est = OpenLoopEstimator()
    est.reset(model, a0, initial_covariance(basis), 600.0)
    C = np.zeros((2, basis.n_modes))
    got = [est.step(Observation(k * 600.0, np.zeros((1, 3)), np.ones(2) * 1e3, C, 1.0)) for k in range(5)]
    np.testing.assert_allclose(got, model.forecast(a0, 600.0, 4), rtol=1e-12)


def test_oracle_in_the_loop_gets_the_truth_projection_and_attains_the_projection_floor(basis):
    """The loop hands the oracle the projection of the true field at t_k (and hands a non-oracle
    nothing); the oracle's field RMSE is then the projection floor, below any other estimate's."""
    from helpers.models import KnownROM, ScriptedPlanner, dataset_from_basis
    from romexp.data.contract import FlowData
    from romexp.sim import Scenario, run_closed_loop
    from romexp.sim.backends import horizontal_rmse

    n = basis.n_modes
    rng = np.random.default_rng(7)
    a = rng.standard_normal((4, n)) * np.sqrt(basis.energies)
    ds = dataset_from_basis(basis, a)
    g = basis.grid
    _Z, Y, X = np.meshgrid(g.z, g.y, g.x, indexing="ij")
    unresolved = 0.5 * np.sin(7 * np.pi * X / X.max()) * np.cos(5 * np.pi * Y / Y.max())  # not in the span
    ds["u"].values[:] += unresolved[None]
    model = KnownROM(basis, np.zeros(n), np.zeros((n, n)), np.zeros((n, n, n)))
    sc = Scenario(duration_h=3.0, dt_min=60.0, start_km=(0.0, 0.0), start_alt_km=20.0, n_sensors=2, noise_mps=0.0)

    class Spy(OpenLoopEstimator):
        def step(self, obs):
            assert obs.truth_coeffs is None
            return super().step(obs)

    res = run_closed_loop(FlowData(ds, ds), model, OracleEstimator(), ScriptedPlanner(), sc)
    run_closed_loop(FlowData(ds, ds), model, Spy(), ScriptedPlanner(), sc)
    fields = np.stack([ds[c].values for c in basis.components], axis=1)
    np.testing.assert_allclose(res.a_hat, basis.project(fields[:3]), rtol=1e-10, atol=1e-12)
    for k in range(3):
        floor = horizontal_rmse(basis, res.a_hat[k], fields[k])
        np.testing.assert_allclose(res.field_rmse[k], floor, rtol=1e-9)
        assert floor > 0.1  # the unresolved part is there
        for d in rng.standard_normal((5, n)) * 0.1:
            assert horizontal_rmse(basis, res.a_hat[k] + d, fields[k]) > floor
    est = OracleEstimator()
    est.reset(model, np.zeros(n), initial_covariance(basis), 600.0)
    with pytest.raises(ValueError, match="true coefficients"):
        est.step(Observation(0.0, np.zeros((1, 3)), np.zeros(2), np.zeros((2, n)), 1.0))


def test_ukf_and_ekf_agree_on_nearly_linear_case(basis):
    from romexp.estimators import UKFEstimator

    model = rotating_rom(basis, period_h=6.0, quad=1e-9)
    dt, n = 600.0, 40
    rng = np.random.default_rng(5)
    a_true = model.forecast(2.0 * np.sqrt(basis.energies), dt, n)
    pos = _sensors(basis.grid, 2)
    _, C = basis.measurement_matrix(pos)
    ekf, ukf = (
        EKFEstimator(process_std_frac=0.05, representation_std_mps=0.0),
        UKFEstimator(process_std_frac=0.05, representation_std_mps=0.0),
    )
    for est in (ekf, ukf):
        est.reset(model, np.zeros(basis.n_modes), initial_covariance(basis), dt)
    diffs, errs = [], []
    for k in range(n + 1):
        y = C @ a_true[k] + 0.1 * rng.standard_normal(C.shape[0])
        obs = Observation(k * dt, pos, y, C, 0.1)
        ae, au = ekf.step(obs), ukf.step(obs)
        diffs.append(np.linalg.norm(ae - au))
        errs.append(np.linalg.norm(ae - a_true[k]))
    assert max(diffs) < 1e-3 * np.linalg.norm(a_true[0])
    np.testing.assert_allclose(ukf.covariance_, ekf.covariance_, rtol=1e-3, atol=1e-6 * np.trace(ekf.covariance_))
    assert errs[-1] < 0.1 * errs[0]
