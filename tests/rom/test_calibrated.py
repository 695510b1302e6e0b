"""Calibrated Galerkin: data whose dynamics are Navier–Stokes (Galerkin) plus unmodelled terms."""

import itertools

import numpy as np
import pytest

from helpers.known_quadratic import dataset, integrate, segment_times, to_pod_frame
from helpers.known_quadratic import rhs as true_rhs
from helpers.models import small_grid, smooth_orthonormal_basis
from romexp.data.contract import segments
from romexp.rom.calibrated import CalibratedGalerkin
from romexp.rom.derivatives import time_derivatives
from romexp.rom.galerkin import PODGalerkin, galerkin_operators

R = 4
NU = 100.0
DT = 600.0


@pytest.fixture(scope="module")
def case():
    """Snapshots ubar + Phi a(t); a(t) follows the Galerkin system of Phi plus an extra damping
    (1/24 h) and forcing that the Galerkin model cannot know: 3 runs of 60 steps, with gaps."""
    basis = smooth_orthonormal_basis(small_grid(nx=7, ny=7, nz=5), r=R, seed=2)
    bG, LG, QG = galerkin_operators(basis, NU)
    rng = np.random.default_rng(0)
    ops = (bG + 1e-5 * rng.standard_normal(R), LG - np.eye(R) / (24 * 3600.0), QG)
    n_seg, n = 3, 60
    A = integrate(*ops, 5.0 * rng.standard_normal((n_seg, R)), DT, n, substeps=2).reshape(-1, R)
    ds = dataset(basis, A, segment_times(n_seg, n + 1, DT))
    return basis, ops, A, ds


def residual(model, ds):
    """Relative RMS of the model's rhs against the rates of its own training coefficients."""
    a, adot = time_derivatives(model.train_coeffs_, ds["time"].values, segments(ds))
    pred = np.array([model.rhs(x) for x in a])
    return float(np.linalg.norm(adot - pred) / np.linalg.norm(adot))


def test_calibrated_fits_training_rates_far_better_than_galerkin(case):
    basis, ops, A, ds = case
    gal = PODGalerkin(n_modes=R, viscosity_m2ps=NU).fit(ds)
    cal = CalibratedGalerkin(n_modes=R, viscosity_m2ps=NU).fit(ds)
    r_gal, r_cal = residual(gal, ds), residual(cal, ds)
    assert r_gal > 0.1  # the unmodelled terms matter
    assert r_cal < 1e-2 * r_gal
    assert cal.train_residual_ == pytest.approx(r_cal, rel=1e-6)
    assert cal.galerkin_residual_ == pytest.approx(r_gal, rel=1e-6)
    # ... because it recovers the true dynamics (in its POD frame)
    g, P = to_pod_frame(cal.basis_, basis)
    want = true_rhs(*ops, A) @ P.T
    got = np.array([cal.rhs(x) for x in g(A)])
    assert np.linalg.norm(got - want) / np.linalg.norm(want) < 2e-3
    np.testing.assert_array_equal(cal.b_galerkin_, gal.b_)
    np.testing.assert_array_equal(cal.L_galerkin_, gal.L_)


def test_never_worse_than_galerkin_and_gamma_interpolates(case):
    _, _, _, ds = case
    gal = PODGalerkin(n_modes=R, viscosity_m2ps=NU).fit(ds)
    r_gal = residual(gal, ds)
    res = []
    for gamma in (1e-6, 1e-3, 1.0, 1e3):
        res.append(residual(CalibratedGalerkin(n_modes=R, viscosity_m2ps=NU, gamma=gamma).fit(ds), ds))
    assert all(r <= r_gal * (1 + 1e-9) for r in res)
    assert all(x < y for x, y in itertools.pairwise(res))  # more pull to Galerkin, larger misfit
    far = CalibratedGalerkin(n_modes=R, viscosity_m2ps=NU, gamma=1e9).fit(ds)
    a = far.train_coeffs_[::37]
    np.testing.assert_allclose(
        [far.rhs(x) for x in a], [gal.rhs(x) for x in a], rtol=1e-5, atol=1e-6 * np.abs(gal.b_).max()
    )
    pure = CalibratedGalerkin(n_modes=R, viscosity_m2ps=NU, gamma=np.inf).fit(ds)
    np.testing.assert_allclose(pure.L_, gal.L_, rtol=1e-12, atol=0)
    np.testing.assert_allclose(pure.Q_, 0.5 * (gal.Q_ + np.transpose(gal.Q_, (0, 2, 1))), rtol=1e-12, atol=1e-30)


def test_gamma_grid_choice_and_bounded_forecasts(case):
    _, _, _, ds = case
    grid = [1e-6, 1e-2, 1.0, np.inf]
    cal = CalibratedGalerkin(n_modes=R, viscosity_m2ps=NU, gamma=grid).fit(ds)
    assert set(cal.validation_errors_) == set(grid) and cal.validation_ == "holdout"
    finite = {k: v for k, v in cal.validation_errors_.items() if np.isfinite(v)}
    assert cal.gamma_ == min(finite, key=finite.get)
    assert cal.validation_errors_[cal.gamma_] < cal.validation_errors_[np.inf]  # beats pure Galerkin
    f = cal.forecast(cal.train_coeffs_[0], 3600.0, 300)
    assert np.all(np.isfinite(f)) and cal.n_blowups_ == 0
    assert cal.Q_.shape == (R, R, R) and cal.train_coeffs_.shape == (ds.sizes["time"], R)


@pytest.mark.parametrize(
    "kw, name",
    [
        ({"gamma": -1.0}, "gamma"),
        ({"gamma": []}, "gamma"),
        ({"gamma": [1.0, np.nan]}, "gamma"),
        ({"holdout_frac": -0.1}, "holdout_frac"),
        ({"viscosity_m2ps": [1.0, 2.0]}, "viscosity_m2ps"),
        ({"n_modes": -3}, "n_modes"),
        ({"max_substep_s": -1}, "max_substep_s"),
    ],
)
def test_constructor_validation_names_parameter(kw, name):
    with pytest.raises(ValueError, match=name):
        CalibratedGalerkin(**kw)
