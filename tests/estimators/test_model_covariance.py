"""EKF/UKF with the model's error statistics: one measurement moves the correlated modes by
the analytic Kalman gain; time-varying measurement sizes against a hand-written Kalman filter."""

import numpy as np
import pytest

from helpers.models import KnownROM, small_grid, smooth_orthonormal_basis
from romexp.estimators import EKFEstimator, UKFEstimator
from romexp.estimators.noise import initial_covariance
from romexp.interfaces import Observation

P_MODEL = np.array([[4.0, 3.0], [3.0, 5.0]])  # m2 s-2, modes correlated
Q_HOURLY = np.array([[0.4, 0.1], [0.1, 0.3]])  # m2 s-2 over 1 h


def _model(with_stats=True, anchored=True):
    basis = smooth_orthonormal_basis(small_grid(5, 5, 3), r=2)
    m = KnownROM(basis, np.zeros(2), np.zeros((2, 2)), np.zeros((2, 2, 2)))  # da/dt = 0: F = I
    if with_stats:
        m.coeff_cov_ = P_MODEL
        m.residual_cov = lambda dt: Q_HOURLY * dt / 3600.0
    m.anchored = anchored  # forecast-error coefficients: 'auto' takes the statistics
    return m


def _obs(C, y, sigma, t=0.0):
    C = np.atleast_2d(np.asarray(C, float))
    return Observation(t=t, positions=np.zeros((C.shape[0] // 2 or 1, 3)), y=np.asarray(y, float), C=C, noise_std=sigma)


def _kf(P, Q, a, C, y, R, first):
    """The plain Kalman filter with F = I."""
    if not first:
        P = P + Q
    S = C @ P @ C.T + R
    K = P @ C.T @ np.linalg.inv(S)
    a = a + K @ (y - C @ a)
    IKC = np.eye(a.size) - K @ C
    return IKC @ P @ IKC.T + K @ R @ K.T, a, K


@pytest.mark.parametrize("cls", [EKFEstimator, UKFEstimator])
def test_one_scalar_measurement_moves_the_correlated_mode_by_the_kalman_gain(cls):
    model, sigma, y = _model(), 0.5, 1.7
    est = cls(representation_std_mps=0.0)
    est.reset(model, np.zeros(2), initial_covariance(model.basis_), 600.0)
    assert est.covariance_source_ == "model"
    a = est.step(_obs([[1.0, 0.0]], [y], sigma))
    K = P_MODEL[:, 0] / (P_MODEL[0, 0] + sigma**2)  # P C^T (C P C^T + R)^-1
    np.testing.assert_allclose(a, K * y, rtol=1e-12)
    assert a[1] > 0.5 * a[0]  # mode 2 moved, unmeasured
    # the next step predicts with Q = residual_cov(dt) and updates again
    P1 = P_MODEL - np.outer(K, K) * (P_MODEL[0, 0] + sigma**2)
    Pp = P1 + Q_HOURLY / 6.0
    K2 = Pp[:, 1] / (Pp[1, 1] + sigma**2)
    a2 = est.step(_obs([[0.0, 1.0]], [-0.4], sigma, 600.0))
    np.testing.assert_allclose(a2, a + K2 * (-0.4 - a[1]), rtol=1e-10)


@pytest.mark.parametrize("cls", [EKFEstimator, UKFEstimator])
def test_diagonal_covariance_leaves_the_unmeasured_mode_alone(cls):
    model, sigma, y = _model(), 0.5, 1.7
    est = cls(representation_std_mps=0.0, covariance="diagonal")
    P0 = initial_covariance(model.basis_)
    est.reset(model, np.zeros(2), P0, 600.0)
    assert est.covariance_source_ == "diagonal"
    a = est.step(_obs([[1.0, 0.0]], [y], sigma))
    np.testing.assert_allclose(a, [P0[0, 0] / (P0[0, 0] + sigma**2) * y, 0.0], rtol=1e-12, atol=1e-15)


def test_auto_falls_back_and_model_is_required_when_asked():
    model = _model(with_stats=False)
    est = EKFEstimator()
    est.reset(model, np.zeros(2), initial_covariance(model.basis_), 600.0)
    assert est.covariance_source_ == "diagonal"
    # a model of the wind itself (not of a forecast's error) keeps the paper's diagonal choice
    # under 'auto', with statistics or without; 'model' takes them when asked
    plain = _model(with_stats=True, anchored=False)
    for cls in (EKFEstimator, UKFEstimator):
        est = cls()
        est.reset(plain, np.zeros(2), initial_covariance(plain.basis_), 600.0)
        assert est.covariance_source_ == "diagonal"
        est = cls(covariance="model")
        est.reset(plain, np.zeros(2), initial_covariance(plain.basis_), 600.0)
        assert est.covariance_source_ == "model"
    with pytest.raises(ValueError, match=r"covariance='model'.*KnownROM"):
        EKFEstimator(covariance="model").reset(model, np.zeros(2), initial_covariance(model.basis_), 600.0)
    with pytest.raises(ValueError, match=r"estimator\.covariance='full'"):
        UKFEstimator(covariance="full")
    with pytest.raises(ValueError, match="process_scale"):
        EKFEstimator(process_scale=0.0)


@pytest.mark.parametrize("cls", [EKFEstimator, UKFEstimator])
def test_measurement_size_may_change_every_step(cls):
    """2, 6, 0 and 4 rows in turn (filterpy is sized once); the filter equals the plain KF."""
    model, sigma = _model(), 0.3
    rng = np.random.default_rng(0)
    est = cls(representation_std_mps=0.1)
    est.reset(model, np.zeros(2), initial_covariance(model.basis_), 1800.0)
    P, a = P_MODEL.copy(), np.zeros(2)
    Q = Q_HOURLY / 2.0
    for k, m in enumerate((2, 6, 0, 4)):
        C, y = rng.standard_normal((m, 2)), rng.standard_normal(m)
        got = est.step(_obs(C, y, sigma, k * 1800.0))
        if m:
            P, a, _ = _kf(P, Q, a, C, y, np.eye(m) * (sigma**2 + 0.01), k == 0)
        else:
            P = P + Q
        np.testing.assert_allclose(got, a, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(est.covariance_, P, rtol=1e-9, atol=1e-12)
