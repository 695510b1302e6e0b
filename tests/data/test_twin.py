"""The identical-twin forecast of the built-in Navier–Stokes source (tiny grids)."""

from __future__ import annotations

import numpy as np
import pytest

from helpers.ns_case import TINY  # the same tiny, short NS configuration
from romexp.data.contract import error_dataset, forecast_fields, stack_velocity
from romexp.data.synthetic import NavierStokesSource

# recorded before the twin existed (commit 453c45f): the default data must not change
TINY_KEY = "41b1d1a50788cb944892"
TINY_TRAIN_SHA = "1fb509c95841681ee274e3bfed0be98960658a1538e827354a66e3220da3c8ba"
TINY_TEST_SHA = "ff50993c768171f8bfc647af89c9b37dc6857cb86bc0199940b0bbe4bdb9b039"
DEFAULT_KEY = "19cf728604506d400513"
TWIN = dict(TINY, train_days=1.0, forecast=True, forecast_every_h=6.0, forecast_init_error_mps=0.5)


@pytest.fixture(scope="module")
def plain():
    return NavierStokesSource(**TINY, use_cache=False).load()


@pytest.fixture(scope="module")
def twin():
    return NavierStokesSource(**TWIN, use_cache=False).load()


def test_default_data_unchanged(plain):
    assert NavierStokesSource().cache_key() == DEFAULT_KEY
    assert NavierStokesSource(**TINY).cache_key() == TINY_KEY
    assert plain.train.attrs["checksum"] == TINY_TRAIN_SHA and plain.test.attrs["checksum"] == TINY_TEST_SHA
    assert not any(v.startswith("forecast") for v in plain.train.variables)


def test_twin_keeps_the_truth_and_resets_every_issue(plain, twin):
    src = NavierStokesSource(**TWIN)
    assert src.cache_key() != NavierStokesSource(**TINY).cache_key()
    assert src.cache_key() != NavierStokesSource(**{**TWIN, "forecast_init_error_mps": 0.6}).cache_key()
    short = NavierStokesSource(**{**TWIN, "train_days": 0.25}, use_cache=False).load()
    np.testing.assert_array_equal(short.test["u"].values, plain.test["u"].values)  # the truth is untouched
    ds = twin.train
    issue = ds["forecast_issue"].values
    assert sorted(set(issue / 3600.0)) == [0.0, 6.0, 12.0, 18.0, 24.0]
    E = stack_velocity(ds, ("u", "v")) - forecast_fields(ds, ("u", "v"))
    at_issue = np.flatnonzero(ds["time"].values == issue)
    for k in at_issue:  # lead 0: the perturbation, horizontal RMS as configured (uniform grid)
        assert np.sqrt(np.mean(E[k] ** 2)) == pytest.approx(0.5, rel=1e-9)
    assert twin.test["forecast_issue"].values.tolist() == [0.0] * 4


def test_model_error_grows_with_lead_and_is_zero_mean():
    src = NavierStokesSource(
        **{**TWIN, "forecast_init_error_mps": 0.0, "forecast_viscosity_error": 0.2, "forecast_forcing_error": 0.2},
        use_cache=False,
    )
    ds = src.load().train
    E = stack_velocity(ds, ("u", "v")) - forecast_fields(ds, ("u", "v"))
    lead = np.round((ds["time"].values - ds["forecast_issue"].values) / 3600.0).astype(int)
    rms = np.array([np.sqrt(np.mean(E[lead == L] ** 2)) for L in range(6)])
    assert rms[0] == 0.0 and np.all(np.diff(rms) > 0), rms
    # perturbation only: the error is centred. Its domain mean is 0 at every time (no k = 0
    # perturbation, and the domain-mean momentum is conserved), its time mean small at every point
    P = NavierStokesSource(**TWIN, use_cache=False).load().train
    e = stack_velocity(error_dataset(P), ("u", "v"))
    rms = np.sqrt(np.mean(e**2))
    assert np.max(np.abs(e.mean(axis=(2, 3, 4)))) < 1e-12 * rms
    assert np.sqrt(np.mean(e.mean(axis=0) ** 2)) < 0.5 * rms


def test_twin_round_trips_through_the_cache(tmp_path, twin):
    src = NavierStokesSource(**TWIN, cache_dir=str(tmp_path))
    a = src.load()
    assert src.cache_path().exists()
    b = src.load()
    for name in ("forecast_u", "forecast_w", "forecast_issue"):
        np.testing.assert_array_equal(b.train[name].values, twin.train[name].values)
        np.testing.assert_array_equal(a.test[name].values, twin.test[name].values)
    assert b.train.attrs["checksum"] == twin.train.attrs["checksum"]


@pytest.mark.parametrize(
    "bad,match",
    [
        (dict(forecast_every_h=1.5), "forecast_every_h=1.5"),
        (dict(forecast_viscosity_error=-1.0), "forecast_viscosity_error=-1.0"),
        (dict(forecast_init_error_mps=-0.1), "forecast_init_error_mps"),
        (dict(forecast_perturbation_kmax=0), "forecast_perturbation_kmax"),
    ],
)
def test_bad_twin_settings_fail_before_work(bad, match):
    with pytest.raises(ValueError, match=match):
        NavierStokesSource(**{**TWIN, **bad}, use_cache=False).load()
