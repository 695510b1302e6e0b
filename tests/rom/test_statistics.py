"""Training error statistics (romexp.rom.statistics) against an Ornstein-Uhlenbeck process.

da = -Theta a dt + B dW sampled every h is exactly a_{k+1} = F a_k + w_k, F = expm(-Theta h),
w_k ~ N(0, Q_1), with the stationary covariance Sigma (Theta Sigma + Sigma Theta^T = B B^T) and
Q_n = Sigma - F^n Sigma F^nT. With the exact map as the model, P0 -> Sigma and Q_n -> Q_n;
tolerances are 5 standard errors of the sample second moments at this sample size.
"""

import numpy as np
import pytest
import scipy.linalg

from romexp.rom.statistics import coefficient_statistics, fit_statistics, uniform_segments

H = 3600.0
THETA = np.array([[1.0 / 6, 0.3 / 6], [-0.5 / 6, 1.0 / 4]]) / H  # 1/s, decay over 4-6 h, rotation
B = np.array([[1.0, 0.0], [0.8, 0.6]]) * 1e-2  # m s-1 / sqrt(s)
SIGMA = scipy.linalg.solve_continuous_lyapunov(THETA, B @ B.T)
F = scipy.linalg.expm(-THETA * H)


def _q(n):
    Fn = np.linalg.matrix_power(F, n)
    return SIGMA - Fn @ SIGMA @ Fn.T


def _simulate(n_seg, T, seed=0):
    rng = np.random.default_rng(seed)
    Lq, Ls = np.linalg.cholesky(_q(1)), np.linalg.cholesky(SIGMA)
    out = []
    for _ in range(n_seg):
        a = np.empty((T, 2))
        a[0] = Ls @ rng.standard_normal(2)
        for k in range(1, T):
            a[k] = F @ a[k - 1] + Lq @ rng.standard_normal(2)
        out.append(a)
    return out


def exact_step(a, dt):
    return (F if dt == H else scipy.linalg.expm(-THETA * dt)) @ a


def _se_iid(C, M):
    """Standard error of the entries of a second moment of M iid N(0, C) vectors."""
    d = np.diag(C)
    return np.sqrt((np.outer(d, d) + C**2) / M)


def _se_ar1(M, lags=200):
    """Standard error of the sample covariance of M samples of the stationary AR(1) a = F a + w:
    Var S_ij = (1/M) sum_tau [G_ii(tau) G_jj(tau) + G_ij(tau) G_ji(tau)], G(tau) = F^tau Sigma."""
    acc = np.zeros((2, 2))
    for tau in range(-lags, lags + 1):
        G = np.linalg.matrix_power(F, abs(tau)) @ SIGMA
        G = G if tau >= 0 else G.T
        acc += np.outer(np.diag(G), np.diag(G)) + G * G.T
    return np.sqrt(acc / M)


@pytest.fixture(scope="module")
def ou():
    segs = _simulate(n_seg=8, T=500)
    return segs, coefficient_statistics(segs, exact_step, H, max_lead_steps=2)


def test_covariance_and_one_step_residual_match_the_analytic_ou(ou):
    segs, st = ou
    M = sum(len(s) for s in segs)
    assert st.n_samples == M and st.n_pairs[1] == M - len(segs) and st.n_pairs[2] == M - 2 * len(segs)
    assert np.all(np.abs(st.cov - SIGMA) < 5 * _se_ar1(M))
    assert np.all(np.abs(st.residual_covs[1] - _q(1)) < 5 * _se_iid(_q(1), st.n_pairs[1]))
    # lead-2 residuals overlap by one innovation: variance at most 3 times the iid one
    assert np.all(np.abs(st.residual_covs[2] - _q(2)) < 5 * np.sqrt(3) * _se_iid(_q(2), st.n_pairs[2]))
    np.testing.assert_array_equal(st.residual_covs[0], 0.0)


def test_a_wrong_model_is_outside_the_tolerance(ou):
    """Persistence as the map gives E[(a_k+1 - a_k)^2] = 2 Sigma - F Sigma - Sigma F^T, not Q_1."""
    segs, _ = ou
    st = coefficient_statistics(segs, lambda a, dt: a, H)
    assert np.any(np.abs(st.residual_covs[1] - _q(1)) > 5 * _se_iid(_q(1), st.n_pairs[1]))
    wrong = 2 * SIGMA - F @ SIGMA - SIGMA @ F.T
    assert np.all(np.abs(st.residual_covs[1] - wrong) < 5 * _se_iid(wrong, st.n_pairs[1]) * 2)


def test_pairs_never_cross_segments():
    """Segments of two samples, each drawn independently from Sigma: a pair across segments
    would add residuals of size ~2 Sigma to half of the pairs."""
    segs = _simulate(n_seg=3000, T=2, seed=1)
    st = coefficient_statistics(segs, exact_step, H)
    assert st.n_pairs[1] == 3000
    assert np.all(np.abs(st.residual_covs[1] - _q(1)) < 5 * _se_iid(_q(1), 3000))
    joined = coefficient_statistics([np.concatenate(segs)], exact_step, H)
    assert np.trace(joined.residual_covs[1]) > 1.5 * np.trace(_q(1))


def test_residual_cov_interpolates_linearly_in_the_lead(ou):
    _, st = ou
    Q1, Q2 = st.residual_covs[1], st.residual_covs[2]
    np.testing.assert_allclose(st.residual_cov(H), Q1, rtol=1e-14)
    np.testing.assert_allclose(st.residual_cov(H / 6), Q1 / 6, rtol=1e-14)  # random-walk part below dt_train
    np.testing.assert_allclose(st.residual_cov(1.5 * H), 0.5 * (Q1 + Q2), rtol=1e-14)
    np.testing.assert_allclose(st.residual_cov(5 * H), Q2 * 2.5, rtol=1e-14)  # beyond the last lead
    # for the OU process the rule is close to the truth at a short lead: Q(h) ~ 2 sym(Theta Sigma) h
    np.testing.assert_allclose(st.residual_cov(600.0), _q(1) / 6, rtol=0.15, atol=0.05 * np.abs(_q(1)).max() / 6)
    with pytest.raises(ValueError, match="dt=0"):
        st.residual_cov(0.0)


def test_bad_input_fails_clearly():
    with pytest.raises(ValueError, match="max_lead_steps"):
        coefficient_statistics([np.zeros((5, 2))], exact_step, H, max_lead_steps=0)
    with pytest.raises(ValueError, match="lead 3"):
        coefficient_statistics([np.zeros((3, 2))], exact_step, H, max_lead_steps=4)
    with pytest.raises(ValueError, match="dt_train"):
        coefficient_statistics([np.zeros((3, 2))], exact_step, -1.0)
    with pytest.raises(ValueError, match="NaN"):
        coefficient_statistics([np.full((3, 2), np.nan)], exact_step, H)


def test_uniform_segments_cut_at_gaps_and_step_changes():
    t = np.array([0, 1, 2, 3, 5, 6, 7, 10, 11], float) * H
    a = np.arange(t.size, dtype=float)[:, None]
    pieces, dt = uniform_segments(a, t, [slice(0, 7), slice(7, 9)])
    assert dt == H
    assert [p[:, 0].tolist() for p in pieces] == [[0, 1, 2, 3], [4, 5, 6], [7, 8]]


def test_pod_models_expose_their_training_statistics():
    """diag P0 of a POD model equals its energies; Q of persistence is the step-to-step spread."""
    from helpers.models import dataset_from_basis, small_grid, smooth_orthonormal_basis
    from romexp.rom.persistence import Persistence

    basis = smooth_orthonormal_basis(small_grid(7, 7, 5), r=2)
    segs = _simulate(n_seg=1, T=200, seed=2)
    ds = dataset_from_basis(basis, segs[0] * 100.0, dt_s=H)
    model = Persistence(n_modes=2).fit(ds)
    np.testing.assert_allclose(np.diag(model.coeff_cov_), model.basis_.energies, rtol=1e-9)
    d = np.diff(model.train_coeffs_, axis=0)
    np.testing.assert_allclose(model.residual_cov(H), d.T @ d / d.shape[0], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(model.residual_cov(H / 2), d.T @ d / d.shape[0] / 2, rtol=1e-9, atol=1e-12)
    st = fit_statistics(model, ds)
    np.testing.assert_allclose(st.cov, model.coeff_cov_, rtol=1e-12)
