"""Peer cross-checks: romexp's operator-inference regression against the ``opinf`` package
(0.6) and its DMD fit against PyDMD, on the same data, to round-off where the problems are
the same (test extras only; skipped without them)."""

import numpy as np
import pytest

from romexp.rom.dmd import fit_dmd
from romexp.rom.regression import fit_operators

opinf = pytest.importorskip("opinf")
pydmd = pytest.importorskip("pydmd")

R, M = 3, 200


def _samples(seed=0):
    rng = np.random.default_rng(seed)
    a = rng.standard_normal((M, R))
    b = rng.standard_normal(R)
    L = rng.standard_normal((R, R))
    Q = rng.standard_normal((R, R, R))
    adot = b + a @ L.T + np.einsum("kij,mi,mj->mk", Q, a, a) + 0.1 * rng.standard_normal((M, R))
    return a, adot


def _opinf_model(a, adot, regularizer):
    ops = [opinf.operators.ConstantOperator(), opinf.operators.LinearOperator(), opinf.operators.QuadraticOperator()]
    solver = opinf.lstsq.TikhonovSolver(regularizer) if regularizer is not None else opinf.lstsq.PlainSolver()
    return opinf.models.ContinuousModel(ops, solver=solver).fit(a.T, adot.T)


def _rhs_ours(ops, x):
    b, L, Q = ops
    return b + x @ L.T + np.einsum("kij,mi,mj->mk", Q, x, x)


def _rhs_peer(model, x):
    return np.stack([model.rhs(0.0, xi) for xi in x])


def test_least_squares_operators_equal_opinf():
    a, adot = _samples()
    ours = fit_operators(a, adot, reg=0.0)
    peer = _opinf_model(a, adot, None)
    x = np.random.default_rng(5).standard_normal((20, R))
    f_ours, f_peer = _rhs_ours(ours, x), _rhs_peer(peer, x)
    np.testing.assert_allclose(f_ours, f_peer, rtol=1e-9, atol=1e-9 * np.abs(f_peer).max())
    # and the linear operator itself (same layout in both)
    np.testing.assert_allclose(ours[1], peer.operators[1].entries, rtol=1e-9, atol=1e-10)


def test_tikhonov_operators_equal_opinf_with_the_column_weights():
    """romexp's (1/m)|D O^T - adot|^2 + reg sum_j s_j^2 |O_j|^2 is opinf's
    |D O^T - adot|^2 + |Gamma O^T|^2 with Gamma = diag(sqrt(m reg) s_j), s_j = RMS of column j."""
    a, adot = _samples(1)
    reg = 0.3
    # opinf's data-matrix columns: [1, a (r), a_i a_j for i >= j, i-major (compressed Kronecker)]
    quad = np.stack([a[:, i] * a[:, j] for i in range(R) for j in range(i + 1)], axis=1)
    D = np.concatenate([np.ones((M, 1)), a, quad], axis=1)
    gamma = np.sqrt(M * reg) * np.sqrt(np.mean(D**2, axis=0))
    ours = fit_operators(a, adot, reg=reg)
    peer = _opinf_model(a, adot, gamma)
    x = np.random.default_rng(6).standard_normal((20, R))
    f_ours, f_peer = _rhs_ours(ours, x), _rhs_peer(peer, x)
    np.testing.assert_allclose(f_ours, f_peer, rtol=1e-8, atol=1e-8 * np.abs(f_peer).max())
    # the weights matter: unweighted Tikhonov of the same strength gives other operators
    plain = _opinf_model(a, adot, np.full(D.shape[1], np.sqrt(M * reg)))
    assert np.abs(_rhs_peer(plain, x) - f_ours).max() > 1e-3 * np.abs(f_ours).max()


def test_dmd_eigenvalues_equal_pydmd():
    """Plain (non-affine, unstabilised, full-rank) DMD: the map A = Y X^+ of PyDMD's exact DMD."""
    rng = np.random.default_rng(2)
    A_true = np.linalg.qr(rng.standard_normal((R, R)))[0] * 0.97
    a = np.zeros((60, R))
    a[0] = rng.standard_normal(R)
    for k in range(59):
        a[k + 1] = A_true @ a[k] + 1e-3 * rng.standard_normal(R)
    fit = fit_dmd(a, dt=3600.0, affine=False, stabilize=False)
    peer = pydmd.DMD(svd_rank=-1, exact=True).fit(a.T)
    ours = np.sort_complex(fit.eigenvalues_raw)
    theirs = np.sort_complex(np.asarray(peer.eigs))
    np.testing.assert_allclose(ours, theirs, rtol=1e-10, atol=1e-12)
    # the full operator from PyDMD's modes and eigenvalues reproduces romexp's map
    Phi = peer.modes
    A_peer = np.real(Phi @ np.diag(peer.eigs) @ np.linalg.pinv(Phi))
    np.testing.assert_allclose(fit.A, A_peer, atol=1e-9)
