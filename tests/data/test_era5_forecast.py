"""data.forecast_paths on data=era5: paired with the truth by valid time, on the same grid."""

from __future__ import annotations

import numpy as np
import pytest

from helpers.era5_files import DATES, fields, write_era5
from romexp.data.contract import validate_dataset
from romexp.data.era5 import ERA5Error, ERA5Source


def _offset(du, issue=None):
    def f(ds):
        ds["u"] = ds["u"] + du
        ds["v"] = ds["v"] - du
        if issue is not None:
            ds.attrs["issue_time"] = issue
        return ds

    return f


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    d = tmp_path_factory.mktemp("fc")
    truth = write_era5(d / "truth.nc", pack=False)
    # one forecast file per day: days 1 and 2 issued at their 00 UTC (no issue recorded), day 3 issued
    # the evening before (recorded in the file)
    fcs = [
        write_era5(
            d / f"fc_{day}.nc",
            dates=(day,),
            seed=0,
            pack=False,
            mutate=_offset(0.5 * (i + 1), f"{np.datetime64(day) - 1}T18:00" if i == 2 else None),
        )
        for i, day in enumerate(DATES)
    ]
    return truth, fcs, d


def test_forecast_paired_by_valid_time(pair):
    truth, _fcs, d = pair
    # the forecast files are made of the same fields per day as the truth's (seed per day 0, see era5_files)
    data = ERA5Source(str(truth), forecast_paths=str(d / "fc_*.nc")).load()
    tr, te = data.train, data.test
    for ds in (tr, te):
        validate_dataset(ds, "era5 with forecast")
        assert {"forecast_u", "forecast_v", "forecast_w"} <= set(ds.data_vars)
        assert ds["forecast_u"].dims == ("time", "z", "y", "x") and ds["forecast_u"].attrs["units"] == "m s-1"
    ref = fields()
    # day 1 of the truth file: the forecast file of day 1 is the same field + 0.5 (seed 0 for both)
    np.testing.assert_allclose(tr["forecast_u"].values[:6] - tr["u"].values[:6], 0.5, atol=1e-5)
    np.testing.assert_allclose(tr["forecast_v"].values[:6] - tr["v"].values[:6], -0.5, atol=1e-5)
    np.testing.assert_allclose(tr["forecast_u"].values[:6], ref["u"][:6, ::-1, ::-1] + 0.5, atol=1e-5)
    # train joins two forecasts: per-time issue (s since the span's t0), 7 days apart
    assert "forecast_issue_time" not in tr.attrs
    np.testing.assert_array_equal(tr["forecast_issue"].values, [0.0] * 6 + [7 * 86400.0] * 6)
    # the test day's forecast was issued 6 h before the span's t0 (recorded in the file)
    assert te.attrs["forecast_issue_time"] == -6 * 3600.0 and "forecast_issue" not in te.coords


def test_forecast_without_w_when_w_is_used(pair, tmp_path):
    truth, _, _ = pair
    f = write_era5(tmp_path / "fuv.nc", variables=("u", "v"))
    with pytest.raises(
        ERA5Error, match=r"fuv\.nc: variable 'w': missing from the forecast .*data\.vertical_wind=false"
    ):
        ERA5Source(str(truth), forecast_paths=str(f)).load()
    data = ERA5Source(str(truth), forecast_paths=str(f), vertical_wind=False).load()
    assert "forecast_w" not in data.test and "w" not in data.test
    np.testing.assert_allclose(data.test["forecast_u"].values, data.test["u"].values, atol=1e-3)


def test_forecast_on_another_grid_or_times_is_refused(pair, tmp_path):
    truth, _, _ = pair
    shifted = write_era5(tmp_path / "shifted.nc", lat=(50.25, 49.75, 49.25, 48.75, 48.25))
    with pytest.raises(
        ERA5Error,
        match=r"shifted\.nc: variable 'latitude': forecast on another grid: latitude "
        r"\[48\.25, .*\] vs the truth's \[48\.0, .*truth\.nc",
    ):
        ERA5Source(str(truth), forecast_paths=str(shifted)).load()
    levels = write_era5(tmp_path / "levels.nc", levels=(10, 30, 50, 70, 125))
    with pytest.raises(ERA5Error, match=r"levels\.nc: variable 'level': forecast on another grid: level"):
        ERA5Source(str(truth), forecast_paths=str(levels)).load()
    short = write_era5(tmp_path / "short.nc", hours=(0, 1, 2, 3, 4))
    with pytest.raises(
        ERA5Error,
        match=r"short\.nc: variable 'time': forecast does not cover 2023-01-10 05:00 of "
        r"the train span .*forecast files cover 2023-01-10 00:00 to 2023-02-03 04:00",
    ):
        ERA5Source(str(truth), forecast_paths=str(short)).load()
    two_days = write_era5(tmp_path / "two.nc", dates=DATES[:2])
    with pytest.raises(ERA5Error, match=r"forecast does not cover 2023-02-03 00:00 of the test span"):
        ERA5Source(str(truth), forecast_paths=str(two_days)).load()
    with pytest.raises(ERA5Error, match=r"data\.forecast_paths: .*nothing.*matches no file"):
        ERA5Source(str(truth), forecast_paths=str(tmp_path / "nothing*.nc")).load()
