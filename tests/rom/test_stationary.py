"""Stationary error statistics (romexp.rom.stationary): shrunk mean, covariance, KL modes, scales,
and the anchored model's OU-consistent P0 / Q on stationary modes."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from helpers.models import small_grid
from romexp.data.grid import Grid
from romexp.rom.anchored import ForecastAnchored
from romexp.rom.ar1 import DampedPersistence
from romexp.rom.stationary import StationaryCovariance, correlation_scales, estimate_covariance, kl_basis, shrunk_mean

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "sim"))
from helpers.forecast_case import forecast_dataset


def _q(grid, nc=2):
    return np.ones(nc)[:, None, None, None] * (grid.cell_volume / grid.volume)[None]


def test_shrunk_mean_keeps_a_shared_bias_and_drops_disagreeing_means():
    g = small_grid(5, 5, 3)
    rng = np.random.default_rng(0)
    bias = rng.standard_normal((2, *g.shape))
    segs = [slice(0, 4), slice(4, 8), slice(8, 12), slice(12, 16)]
    same = np.repeat(bias[None], 16, axis=0)  # every episode the same mean
    m, f = shrunk_mean(same, segs, _q(g))
    assert f == pytest.approx(1.0) and np.allclose(m, bias)
    signs = np.repeat([1.0, -1.0, 1.0, -1.0], 4)[:, None, None, None, None]
    m, f = shrunk_mean(signs * bias[None] + 0.01 * bias[None], segs, _q(g))  # means +-bias: noise
    assert f == 0.0 and np.all(m == 0.0)


def test_estimate_covariance_recovers_a_known_horizontal_correlation():
    g = small_grid(24, 24, 2, half_km=575.0)
    rng = np.random.default_rng(1)
    # AR(1) along x with rho per 50 km step, independent along y, levels, components and times
    rho, T = 0.8, 120
    E = np.empty((T, 2, 2, 24, 24))
    E[..., 0] = rng.standard_normal(E.shape[:-1])
    for i in range(1, 24):
        E[..., i] = rho * E[..., i - 1] + np.sqrt(1 - rho**2) * rng.standard_normal(E.shape[:-1])
    cov = estimate_covariance(E, g, [slice(0, T)], np.arange(T) * 3600.0)
    np.testing.assert_allclose(cov.corr_x[:4], rho ** np.arange(4), atol=0.03)
    assert abs(cov.corr_y[1]) < 0.03 and abs(cov.corr_t[1]) < 0.03
    np.testing.assert_allclose(np.diag(cov.vertical), 1.0, atol=0.03)


def test_kl_basis_is_orthonormal_and_its_spectrum_is_the_mean_square():
    g = small_grid(7, 6, 3)
    nc, nz = 2, 3
    A = np.random.default_rng(2).standard_normal((nc * nz, nc * nz))
    Cv = A @ A.T / 6
    cov = StationaryCovariance(
        vertical=Cv,
        corr_x=0.7 ** np.arange(7),
        corr_y=0.5 ** np.arange(6),
        corr_t=np.ones(1),
        dx=float(np.diff(g.x)[0]),
        dy=float(np.diff(g.y)[0]),
        dt=np.nan,
    )
    b = kl_basis(cov, g, ("u", "v"), np.ones(2), np.zeros((2, *g.shape)), n_modes=20)
    G = b.inner(b.modes, b.modes)
    np.testing.assert_allclose(G, np.eye(20), atol=1e-10)
    assert np.all(np.diff(b.energies) <= 1e-12)
    # total variance tr(W C): column weights per level times Cv's diagonal, x y weights summing to 1
    wv = _q(g).sum(axis=(2, 3)).reshape(-1)
    assert b.spectrum.sum() == pytest.approx(float(wv @ np.diag(Cv)), rel=0.05)  # trapezoid ends vs uniform
    with pytest.raises(ValueError, match="n_modes"):
        kl_basis(cov, g, ("u", "v"), np.ones(2), np.zeros((2, *g.shape)), n_modes=10_000)


def test_correlation_scales_recover_squared_exponential_lengths():
    g = Grid(x=np.arange(21) * 50e3, y=np.arange(21) * 50e3, z=np.linspace(14e3, 20e3, 7), periodic=())
    l, lz, tau = 300e3, 1500.0, 6 * 3600.0
    dz = np.abs(g.z[:, None] - g.z[None])
    Rz = np.exp(-0.5 * (dz / lz) ** 2)
    Cv = np.kron(np.eye(2), 4.0 * Rz)
    se = lambda h, s: np.exp(-0.5 * (h / s) ** 2)  # noqa: E731
    cov = StationaryCovariance(
        vertical=Cv,
        corr_x=se(np.arange(21) * 50e3, l),
        corr_y=se(np.arange(21) * 50e3, l),
        corr_t=se(np.arange(48) * 3600.0, tau),
        dx=50e3,
        dy=50e3,
        dt=3600.0,
    )
    s = correlation_scales(cov, g, 2)
    assert s["length_m"] == pytest.approx(l, rel=1e-6)
    assert s["length_alt_m"] == pytest.approx(lz, rel=1e-6)
    assert s["time_s"] == pytest.approx(tau, rel=1e-6)
    assert s["std_mps"] == pytest.approx(2.0)


def test_stationary_anchored_model_p0_is_the_kl_spectrum_and_q_keeps_it_stationary():
    g = small_grid(9, 9, 3)
    ds = forecast_dataset(g, n=24, every=6, noise=0.3)
    m = ForecastAnchored(DampedPersistence(n_modes=6, modes="stationary", tau_min_h=0.5, tau_max_h=48.0)).fit(ds)
    lam = m.basis_.energies
    np.testing.assert_allclose(m.coeff_cov_, np.diag(lam))
    np.testing.assert_allclose(m.basis_.inner(m.basis_.modes, m.basis_.modes), np.eye(6), atol=1e-10)
    assert np.all(m.error_model.m_ == 0.0)  # anomalies relax to 0
    for dt in (600.0, 3600.0):
        F = m.step_jacobian(np.zeros(6), dt)
        # P = diag(lam) is a fixed point of the prediction F P F^T + Q(dt) (the OU process is stationary)
        np.testing.assert_allclose(F @ np.diag(lam) @ F.T + m.residual_cov(dt), np.diag(lam), rtol=1e-3, atol=1e-12)
    assert m.error_scales_ is not None and m.error_scales_["length_m"] > 0
    with pytest.raises(ValueError, match="modes"):
        DampedPersistence(modes="kl")
