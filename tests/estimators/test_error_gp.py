"""The forecast-error GP against scikit-learn's regressor, and its grid evaluation against its points."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, Matern

from romexp.estimators.error_gp import ErrorGP


def _filled(n=40, seed=0, **kw):
    rng = np.random.default_rng(seed)
    gp = ErrorGP(**kw)
    X = np.column_stack(
        [
            rng.uniform(-3e5, 3e5, n),
            rng.uniform(-3e5, 3e5, n),
            rng.uniform(6000, 9000, n),
            np.sort(rng.uniform(0, 3e4, n)),
        ]
    )
    E = rng.normal(size=(n, 2))
    for x, e in zip(X, E, strict=True):
        gp.add(*x, *e)
    return gp, X, E


def test_posterior_mean_equals_scikit_learn():
    gp, X, E = _filled(
        length_scale_km=200.0, length_scale_pa=500.0, time_scale_h=4.0, signal_std_mps=1.3, noise_std_mps=0.2
    )
    kernel = ConstantKernel(1.3**2, "fixed") * RBF([200e3, 200e3, 500.0, 4 * 3600.0], "fixed")
    sk = GaussianProcessRegressor(kernel=kernel, alpha=0.2**2, optimizer=None, normalize_y=False).fit(X, E)
    rng = np.random.default_rng(5)
    Q = np.column_stack(
        [rng.uniform(-4e5, 4e5, 30), rng.uniform(-4e5, 4e5, 30), rng.uniform(5500, 9500, 30), rng.uniform(0, 5e4, 30)]
    )
    np.testing.assert_allclose(gp.mean_points(*Q.T), sk.predict(Q), atol=1e-9)


def test_exponential_kernel_is_ble_windgp_matern_half():
    """kernel="exponential" is BLE's WindGP model: scikit-learn's Matern(nu=1/2) with BLE's scales."""
    gp, X, E = _filled(
        length_scale_km=357.0, length_scale_pa=326.0, time_scale_h=9.6, signal_std_mps=3.6,
        noise_std_mps=0.05**0.5, kernel="exponential",
    )  # fmt: skip
    kernel = 3.6**2 * Matern([357e3, 357e3, 326.0, 34560.0], "fixed", nu=0.5)
    sk = GaussianProcessRegressor(kernel=kernel, alpha=0.05, optimizer=None).fit(X, E)
    rng = np.random.default_rng(6)
    Q = np.column_stack(
        [rng.uniform(-4e5, 4e5, 30), rng.uniform(-4e5, 4e5, 30), rng.uniform(5500, 9500, 30), rng.uniform(0, 5e4, 30)]
    )
    np.testing.assert_allclose(gp.mean_points(*Q.T), sk.predict(Q), atol=1e-9)
    with pytest.raises(ValueError, match=r"correction\.kernel='matern'"):
        ErrorGP(kernel="matern")


@pytest.mark.parametrize("kernel", ["squared_exponential", "exponential"])
def test_grid_mean_equals_point_mean(kernel):
    gp, _, _ = _filled(kernel=kernel)
    t, p, y, x = np.array([1e4, 3e4]), np.linspace(6000, 9000, 4), np.linspace(-2e5, 2e5, 5), np.linspace(-3e5, 3e5, 6)
    G = gp.mean_grid(t, p, y, x)
    T, P, Y, X = np.meshgrid(t, p, y, x, indexing="ij")
    np.testing.assert_allclose(
        G, gp.mean_points(X.ravel(), Y.ravel(), P.ravel(), T.ravel()).reshape(G.shape), atol=1e-12
    )


def test_window_and_capacity_and_decay():
    gp = ErrorGP(window_h=1.0, max_points=5, time_scale_h=1.0, noise_std_mps=0.01)
    for k in range(30):
        gp.add(0.0, 0.0, 8000.0, k * 180.0, 2.0, -1.0)
    assert gp.n_points == 5  # the newest five, all inside the last hour
    assert gp.X_[:, 3].min() == 25 * 180.0
    now = gp.mean_points(0.0, 0.0, 8000.0, 29 * 180.0)[0]
    np.testing.assert_allclose(now, [2.0, -1.0], atol=0.05)  # a nearly exact measurement is reproduced
    later = gp.mean_points(0.0, 0.0, 8000.0, 29 * 180.0 + 4 * 3600.0)[0]
    assert np.all(np.abs(later) < 0.01)  # four time scales on: back to the forecast
    far = gp.mean_points(2e6, 0.0, 8000.0, 29 * 180.0)[0]
    assert np.all(np.abs(far) < 1e-6)
    gp.add(np.nan, 0.0, 8000.0, 1e5, 1.0, 1.0)  # a missing measurement is ignored
    assert gp.n_points == 5


def test_empty_gp_is_the_forecast_and_bad_params():
    gp = ErrorGP()
    assert np.all(gp.mean_grid([0.0], [8000.0], [0.0], [0.0, 1.0]) == 0)
    with pytest.raises(ValueError, match=r"correction\.length_scale_pa"):
        ErrorGP(length_scale_pa=-1)
