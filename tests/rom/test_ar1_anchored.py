"""Damped persistence (AR(1) per mode) and the forecast-anchored flow model."""

from __future__ import annotations

import itertools
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from helpers.models import dataset_from_basis, smooth_orthonormal_basis
from romexp.data.contract import error_dataset, segments, stack_velocity
from romexp.rom.anchored import ForecastAnchored
from romexp.rom.ar1 import DampedPersistence, fit_ar1
from romexp.rom.dmd import DMDModel
from romexp.rom.opinf import OpInf

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "sim"))
from helpers.forecast_case import forecast_dataset

DT = 3600.0


def ou(n, tau_s, m, std, seed=0, dt=DT):
    """Exact OU samples: a_{k+1} = m + phi (a_k - m) + sqrt(1 - phi^2) std xi."""
    rng = np.random.default_rng(seed)
    phi = np.exp(-dt / np.asarray(tau_s))
    a = np.empty((n, len(phi)))
    a[0] = m
    for k in range(n - 1):
        a[k + 1] = m + phi * (a[k] - m) + np.sqrt(1 - phi**2) * std * rng.standard_normal(len(phi))
    return a


def test_fit_ar1_recovers_known_tau_and_mean():
    tau = np.array([3.0, 8.0, 20.0]) * 3600.0
    m = np.array([0.5, -1.0, 2.0])
    a = ou(20000, tau, m, std=np.array([1.0, 2.0, 0.5]))
    tau_hat, m_hat = fit_ar1(a, DT)
    np.testing.assert_allclose(tau_hat, tau, rtol=0.08)
    np.testing.assert_allclose(m_hat, m, atol=0.15)


def test_fit_ar1_never_pairs_across_segments():
    tau = np.array([4.0 * 3600.0])
    parts = [ou(400, tau, np.array([0.0]), np.array([1.0]), seed=s) + 10.0 * s for s in range(6)]
    a = np.concatenate(parts)  # each piece is offset: pairs across the cuts would look persistent
    edges = np.cumsum([0] + [len(p) for p in parts])
    segs = [slice(int(x), int(y)) for x, y in itertools.pairwise(edges)]
    good, _ = fit_ar1(a - np.repeat(10.0 * np.arange(6), 400)[:, None], DT, segs)
    mixed, _ = fit_ar1(a, DT)
    assert good[0] == pytest.approx(tau[0], rel=0.2)
    assert mixed[0] > 3 * tau[0]
    grow = np.exp(np.arange(50) * 0.1)[:, None]  # a growing series is clipped to persistence
    assert fit_ar1(grow, DT)[0][0] == math.inf


def test_damped_persistence_model_is_the_ou_relaxation(grid):
    basis = smooth_orthonormal_basis(grid, r=2)
    a = ou(600, np.array([2.0, 6.0]) * 3600.0, np.zeros(2), np.array([3.0, 1.0]), seed=4)
    model = DampedPersistence(n_modes=2).fit(dataset_from_basis(basis, a, DT))
    np.testing.assert_allclose(np.sort(model.tau_), [2.0 * 3600, 6.0 * 3600], rtol=0.25)
    np.testing.assert_allclose(model.L_, np.diag(-1.0 / model.tau_))
    a0 = np.array([2.0, -1.0])
    traj = model.forecast(a0, 600.0, 36)
    exact = model.m_ + (a0 - model.m_) * np.exp(-np.arange(37)[:, None] * 600.0 / model.tau_)
    np.testing.assert_allclose(traj, exact, rtol=1e-6, atol=1e-6)  # RK4, h = tau / 12
    with pytest.raises(ValueError, match="tau_min_h"):
        DampedPersistence(tau_min_h=0.01)


def test_anchored_fits_the_error_and_exposes_statistics(grid):
    train = forecast_dataset(grid, n=40, every=5, seed=3)
    model = ForecastAnchored(DampedPersistence(n_modes=3)).fit(train)
    err = error_dataset(train)
    assert model.anchored and model.basis_ is model.error_model.basis_
    e = stack_velocity(err)
    np.testing.assert_allclose(model.basis_.mean, e.mean(axis=0), atol=1e-12)  # ebar
    a = model.basis_.project(e)
    np.testing.assert_allclose(model.coeff_cov_, np.cov(a, rowvar=False, bias=True), atol=1e-10)
    X = np.concatenate([a[s][:-1] for s in segments(err)])
    Y = np.concatenate([a[s][1:] for s in segments(err)])
    res = Y - np.array([model.step(x, DT) for x in X])
    np.testing.assert_allclose(model.residual_cov(DT), res.T @ res / len(res), atol=1e-10)
    np.testing.assert_allclose(model.residual_cov(600.0), model.residual_cov(DT) / 6.0)
    assert len(X) == 40 - 8  # 8 segments of 5: no pair across a forecast issue
    np.testing.assert_array_equal(model.forecast(a[0], 600.0, 4), model.error_model.forecast(a[0], 600.0, 4))


@pytest.mark.parametrize(
    "inner", [lambda: OpInf(n_modes=3, regularizers=[1e-1, 1.0, 10.0]), lambda: DMDModel(n_modes=3)]
)
def test_other_error_models_plug_in(grid, inner):
    train = forecast_dataset(grid, n=40, every=5, seed=3)
    model = ForecastAnchored(inner()).fit(train)
    assert model.basis_.n_modes == 3 and model.forecast(np.ones(3), 600.0, 6).shape == (7, 3)
    assert np.all(np.isfinite(model.residual_cov(600.0)))


def test_forecast_only_and_bad_parameters(grid):
    train = forecast_dataset(grid, n=12)
    m = ForecastAnchored(None).fit(train)
    assert m.basis_.n_modes == 0 and np.all(m.basis_.mean == 0)
    assert m.forecast(np.zeros(0), 600.0, 5).shape == (6, 0) and m.coeff_cov_.shape == (0, 0)
    with pytest.raises(ValueError, match="planning_tol_mps"):
        ForecastAnchored(None, planning_tol_mps=0)
    with pytest.raises(ValueError, match="error_model"):
        ForecastAnchored("pod")
