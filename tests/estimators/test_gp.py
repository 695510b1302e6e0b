"""GP correction: exact recovery in the span, decay to the prior, and agreement with the dense
GP formula and with scikit-learn's regressor on a small case."""

import numpy as np
import pytest

from helpers.models import KnownROM, small_grid, smooth_orthonormal_basis
from romexp.estimators.gp import JITTER, GPCorrection, signal_variance
from romexp.estimators.noise import initial_covariance, representation_std
from romexp.interfaces import Observation


def _model(r=4, grid=None):
    basis = smooth_orthonormal_basis(grid or small_grid(6, 6, 4), r=r)
    return KnownROM(basis, np.zeros(r), np.zeros((r, r)), np.zeros((r, r, r)))


def _reset(gp, model):
    gp.reset(model, np.zeros(model.basis_.n_modes), initial_covariance(model.basis_), 600.0)
    return gp


def _obs(basis, pos, a, t, sigma=0.0, rng=None):
    _, C = basis.measurement_matrix(pos)
    y = C @ a + (sigma * rng.standard_normal(C.shape[0]) if sigma else 0.0)
    return Observation(t=t, positions=pos, y=y, C=C, noise_std=sigma)


def _grid_points(g):
    Z, Y, X = np.meshgrid(g.z, g.y, g.x, indexing="ij")
    return np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])


def test_noise_free_measurements_at_every_grid_point_recover_the_coefficients():
    model = _model()
    basis = model.basis_
    a = np.array([2.0, -1.5, 0.7, 3.0])
    gp = _reset(GPCorrection(length_scale_km=150.0, length_scale_alt_km=3.0, max_points=500), model)
    got = gp.step(_obs(basis, _grid_points(basis.grid), a, 0.0))
    np.testing.assert_allclose(got, a, rtol=1e-5, atol=1e-5 * np.abs(a).max())


def test_far_from_every_measurement_the_correction_is_the_prior_mean():
    model = _model()
    basis = model.basis_
    a = np.array([2.0, -1.5, 0.7, 3.0])
    near = np.array([[0.0, 0.0, 22e3]])
    far = near + [[30 * 300e3, 0.0, 0.0]]  # 30 length scales east
    gp = _reset(GPCorrection(window_h=48.0), model)
    a_near = gp.step(_obs(basis, near, a, 0.0, 0.0))
    assert np.linalg.norm(a_near) > 0.01 * np.linalg.norm(a)  # one point: a local correction
    # no new data: the estimate relaxes by the time kernel exactly (one point: a(t) = a(t0) k_t(t - t0))
    for t in (3600.0, 6 * 3600.0, 12 * 3600.0):
        empty = Observation(t=t, positions=np.zeros((0, 3)), y=np.zeros(0), C=np.zeros((0, 4)), noise_std=0.0)
        np.testing.assert_allclose(gp.step(empty), a_near * np.exp(-0.5 * (t / (6 * 3600.0)) ** 2), rtol=1e-12)
    # the same measurement far away does not move the field
    obs = _obs(basis, near, a, 0.0)
    gp = _reset(GPCorrection(), model)
    a_far = gp.step(Observation(t=0.0, positions=far, y=obs.y, C=obs.C, noise_std=0.0))
    assert np.linalg.norm(a_far) < 1e-12 * np.linalg.norm(a_near)


def test_dense_formula_and_sklearn_agree_with_the_cached_implementation():
    """Three fixed sensors and a moving agent for 12 steps; the window and the cap both drop points."""
    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import RBF, ConstantKernel

    model = _model(r=3, grid=small_grid(7, 6, 5))
    basis = model.basis_
    rng = np.random.default_rng(3)
    gp = _reset(
        GPCorrection(length_scale_km=250.0, length_scale_alt_km=4.0, time_scale_h=1.5, window_h=1.0, max_points=20),
        model,
    )
    sensors = np.array([[-2e5, 1e5, 20e3], [3e5, -2e5, 25e3], [0.0, 3e5, 18e3]])
    hist = []
    for k in range(12):
        t = k * 600.0
        agent = np.array([[-4e5 + 6e4 * k, 5e4 * np.sin(k), 16e3 + 1e3 * k]])
        pos = np.vstack([sensors, agent]) if k % 3 else agent  # sensors report 2 steps in 3
        obs = _obs(basis, pos, rng.standard_normal(3) * np.sqrt(basis.energies), t, 0.3, rng)
        got = gp.step(obs)
        hist += [(p, t, d) for p, d in zip(pos, obs.y.reshape(-1, 2))]
    kept = [h for h in hist if t - h[1] <= 3600.0][-20:]
    assert len(kept) == 20 and len([h for h in hist if t - h[1] <= 3600.0]) > 20
    X = np.array([h[0] for h in kept])
    T = np.array([h[1] for h in kept])
    D = np.array([h[2] for h in kept])
    np.testing.assert_array_equal(gp.X_, X)
    s2 = signal_variance(model)
    l, lz, tau = 250e3, 4e3, 1.5 * 3600.0

    def k4(A, B):
        d = A[:, None, :] - B[None, :, :]
        return s2 * np.exp(
            -0.5 * ((d[..., 0] ** 2 + d[..., 1] ** 2) / l**2 + d[..., 2] ** 2 / lz**2 + d[..., 3] ** 2 / tau**2)
        )

    X4 = np.column_stack([X, T])
    G4 = np.column_stack(
        [_grid_points(basis.grid), np.full(basis.grid.x.size * basis.grid.y.size * basis.grid.z.size, t)]
    )
    noise = np.full(len(kept), 0.09) + JITTER * s2
    mean = k4(G4, X4) @ np.linalg.solve(k4(X4, X4) + np.diag(noise), D)  # (G, 2) dense formula
    shape = basis.mean.shape[1:]
    dense = basis.project(basis.mean + np.stack([mean[:, 0].reshape(shape), mean[:, 1].reshape(shape)]))
    np.testing.assert_allclose(got, dense, rtol=1e-9, atol=1e-12 * np.abs(dense).max())
    kern = ConstantKernel(s2, "fixed") * RBF([l, l, lz, tau], "fixed")
    sk = np.stack(
        [GaussianProcessRegressor(kern, alpha=noise, optimizer=None).fit(X4, D[:, c]).predict(G4) for c in (0, 1)]
    )
    skl = basis.project(basis.mean + sk.reshape((2,) + shape))
    np.testing.assert_allclose(got, skl, rtol=1e-8, atol=1e-11 * np.abs(skl).max())


def test_signal_variance_from_the_model_statistics():
    """For a (u, v) basis with orthonormal modes, the mean of Var u and Var v is tr(P) / 2."""
    model = _model()
    b = model.basis_
    np.testing.assert_allclose(signal_variance(model), b.energies.sum() / 2 + representation_std(b) ** 2, rtol=1e-12)
    model.coeff_cov_ = np.diag(b.energies) + 0.5
    np.testing.assert_allclose(
        signal_variance(model), (b.energies.sum() + 2.0) / 2 + representation_std(b) ** 2, rtol=1e-12
    )
    gp = _reset(GPCorrection(signal_std_mps=2.0), model)
    assert gp.signal_var_ == 4.0


@pytest.mark.parametrize(
    "kw, key",
    [
        ({"length_scale_km": 0}, "length_scale_km"),
        ({"window_h": -1}, "window_h"),
        ({"max_points": 0}, "max_points"),
        ({"max_points": 2.5}, "max_points"),
        ({"signal_std_mps": 0.0}, "signal_std_mps"),
    ],
)
def test_bad_parameters_fail_in_the_constructor(kw, key):
    with pytest.raises(ValueError, match=f"estimator.{key}="):
        GPCorrection(**kw)


def test_null_scales_come_from_the_models_training_error_statistics():
    model = _model()
    model.error_scales_ = {"length_m": 210e3, "length_alt_m": 800.0, "time_s": 5 * 3600.0, "std_mps": 1.0}
    gp = _reset(GPCorrection(length_scale_km=None, length_scale_alt_km=None, time_scale_h=2.0), model)
    assert (gp.l_, gp.lz_, gp.tau_) == (210e3, 800.0, 2 * 3600.0)  # a given scale wins
    with pytest.raises(ValueError, match="length_scale_km"):
        _reset(GPCorrection(length_scale_km=None), _model())  # no statistics: one clear error
