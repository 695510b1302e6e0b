"""GRIB through cfgrib, on files the test writes with eccodes, through the reader users use."""

from __future__ import annotations

import numpy as np
import pytest

from helpers.era5_files import DATES, LEVELS, Z_OFFSET_M, fields, write_era5, write_grib
from romexp.data.era5 import ERA5Source, standard_atmosphere_altitude

H3 = (0, 1, 2)

pytest.importorskip("cfgrib", reason="cfgrib (the era5 / test extra) is not installed")
pytest.importorskip("eccodes", reason="eccodes (the era5 / test extra) is not installed")


@pytest.fixture(scope="module")
def grib(tmp_path_factory):
    d = tmp_path_factory.mktemp("grib")
    return [write_grib(d / f"an_{day}.grib2", dates=(day,), hours=H3, seed=i) for i, day in enumerate(DATES[:2])]


def test_grib_analyses_read_like_netcdf(grib, tmp_path):
    data = ERA5Source([str(p) for p in grib], check_altitudes_km=[22.0]).load()
    nc = [
        write_era5(tmp_path / "a.nc", dates=DATES[:1], hours=H3, pack=False, seed=0),
        write_era5(tmp_path / "b.nc", dates=DATES[1:2], hours=H3, pack=False, seed=1),
    ]
    ref = ERA5Source([str(p) for p in nc]).load()
    for span in ("train", "test"):
        a, b = getattr(data, span), getattr(ref, span)
        assert a.sizes == b.sizes == {"time": len(H3), "z": len(LEVELS), "y": 5, "x": 5}
        for v in ("u", "v", "w"):
            np.testing.assert_allclose(a[v].values, b[v].values, atol=1e-4 * max(1.0, np.abs(b[v].values).max()))
        np.testing.assert_allclose(a["x"].values, b["x"].values, atol=1e-6)  # 278..280 E -> -82..-80
        np.testing.assert_array_equal(a["time"].values, b["time"].values)
    # gh (gpm) in GRIB: altitudes from the geopotential height, not divided by g again
    alt = standard_atmosphere_altitude(np.array(sorted(LEVELS, reverse=True)) * 100.0) + Z_OFFSET_M
    np.testing.assert_allclose(data.train["z"].values, alt, atol=0.5)
    assert data.train.attrs["altitude_source"] == "geopotential"


def test_grib_forecast_with_lead_steps_as_forecast_paths(grib, tmp_path):
    fc = write_grib(tmp_path / "fc.grib2", dates=DATES[1:2], hours=H3, seed=1, issue=f"{DATES[1]}T00", offset_mps=1.5)
    prev = write_grib(
        tmp_path / "fc0.grib2", dates=DATES[:1], hours=H3, seed=0, issue=f"{DATES[0]}T00", offset_mps=-0.5
    )
    data = ERA5Source([str(p) for p in grib], forecast_paths=[str(prev), str(fc)]).load()
    te, tr = data.test, data.train
    np.testing.assert_allclose(te["forecast_u"].values - te["u"].values, 1.5, atol=1e-3)
    np.testing.assert_allclose(tr["forecast_v"].values - tr["v"].values, -0.5, atol=1e-3)
    np.testing.assert_allclose(te["forecast_w"].values, te["w"].values, atol=1e-6)
    assert te.attrs["forecast_issue_time"] == 0.0 and tr.attrs["forecast_issue_time"] == 0.0
    truth = fields(dates=DATES[1:2], hours=H3, seed=1)
    np.testing.assert_allclose(te["forecast_u"].values, truth["u"][:, ::-1, ::-1] + 1.5, atol=1e-3)
