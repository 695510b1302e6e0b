"""ERA5 reading, geometry, quadrature, derivatives, splitting and bad data, on small files of both layouts."""

from __future__ import annotations

import logging

import netCDF4
import numpy as np
import pytest
import xarray as xr

from helpers.era5_files import DATES, HOURS, LAT, LEVELS, LON, Z_OFFSET_M, fields, write_days, write_era5
from romexp.data.contract import DatasetError, segments, validate_dataset
from romexp.data.era5 import G0, R_D, R_EARTH, ERA5Error, ERA5Source, standard_atmosphere_altitude
from romexp.data.grid import Grid


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("era5")
    return {
        "current": write_era5(d / "current.nc", "current"),
        "legacy": write_era5(d / "legacy.nc", "legacy"),
        "folder": d,
    }


@pytest.fixture(scope="module")
def current(files):
    return ERA5Source(str(files["current"])).load()


def test_both_layouts_read_to_the_same_contract_dataset(files, current):
    leg = ERA5Source(str(files["legacy"])).load()
    for span in ("train", "test"):
        a, b = getattr(current, span), getattr(leg, span)
        validate_dataset(a, "current")
        validate_dataset(b, "legacy")
        assert tuple(a["u"].dims) == ("time", "z", "y", "x")
        assert set(a.data_vars) == set(b.data_vars) == {"u", "v", "w", "cell_volume"}
        for c in ("time", "segment", "pressure"):
            np.testing.assert_array_equal(a[c].values, b[c].values)
        np.testing.assert_allclose(a["z"].values, b["z"].values, rtol=1e-12)
        for c in ("x", "y"):  # legacy lat/lon are float32
            np.testing.assert_allclose(a[c].values, b[c].values, atol=1.0)
        for v in ("u", "v", "w"):
            np.testing.assert_allclose(a[v].values, b[v].values, rtol=0, atol=1e-9)
        np.testing.assert_allclose(a["cell_volume"].values, b["cell_volume"].values, rtol=1e-6)
        assert a.attrs["t0"] == b.attrs["t0"]
        assert "periodic" not in a.attrs and "inner_product_weights" not in a.attrs
        assert a.attrs["source"] == "era5" and a.attrs["viscosity_x"] > 0
    assert current.train.attrs["t0"] == f"{DATES[0]}T00:00:00"
    assert current.test.attrs["t0"] == f"{DATES[-1]}T00:00:00"


def test_packing_is_decoded(files, current):
    with netCDF4.Dataset(files["legacy"]) as nc:
        nc.set_auto_maskandscale(False)
        raw = nc.variables["u"]
        assert raw.dtype == np.int16 and "scale_factor" in raw.ncattrs()
        scale = float(raw.scale_factor)
    truth = fields()
    u_true = truth["u"][:12]  # train: first two days; (time, level asc, lat desc, lon)
    # contract order: z up = pressure down = levels (10, 30, 70, 125) reversed; y north = lat reversed
    u_true = u_true[:, ::-1, ::-1, :]
    np.testing.assert_allclose(current.train["u"].values, u_true, rtol=0, atol=scale)
    assert np.abs(current.train["u"].values - u_true).max() > 0  # really quantized, really decoded


def test_known_point_lands_at_known_xy(current):
    ds = current.train
    assert ds.attrs["lat0"] == 49.0 and ds.attrs["lon0"] == -81.0
    # lat 50 N, lon 80 W: 1 degree north (R pi/180) and 1 degree east at cos(49 N)
    iy, ix = int(np.argmax(ds["lat"].values == 50.0)), int(np.argmax(ds["lon"].values == -80.0))
    assert ds["y"].values[iy] == pytest.approx(111_194.93, abs=0.01)
    assert ds["x"].values[ix] == pytest.approx(72_950.44, abs=0.01)
    assert ds["x"].values[2] == 0.0 and ds["y"].values[2] == 0.0
    assert np.all(np.diff(ds["y"].values) > 0) and np.all(np.diff(ds["lat"].values) > 0)
    # the value at (50 N, 80 W, 10 hPa, first hour) is the file's
    truth = fields()
    top = list(LEVELS).index(10)
    np.testing.assert_allclose(
        ds["u"].values[0, -1, iy, ix], truth["u"][0, top, LAT.index(50.0), LON.index(-80.0)], atol=1e-2
    )
    assert "equirectangular" in ds.attrs["projection"]


def test_altitude_from_geopotential(current):
    ds = current.train
    expected = standard_atmosphere_altitude(np.array(sorted(LEVELS, reverse=True)) * 100.0) + Z_OFFSET_M
    np.testing.assert_allclose(ds["z"].values, expected, atol=1.0)
    assert ds.attrs["altitude_source"] == "geopotential"
    np.testing.assert_array_equal(ds["pressure"].values, [12500.0, 7000.0, 3000.0, 1000.0])


def test_standard_atmosphere_fallback(tmp_path):
    assert standard_atmosphere_altitude([10000.0])[0] == pytest.approx(16_180.0, abs=5.0)  # 100 hPa
    assert standard_atmosphere_altitude([1000.0])[0] == pytest.approx(31_055.0, abs=10.0)  # 10 hPa
    assert standard_atmosphere_altitude([22632.06])[0] == pytest.approx(11_000.0, abs=0.1)
    f = write_era5(tmp_path / "noz.nc", levels=(10, 100, 125), variables=("u", "v", "w", "t"))
    ds = ERA5Source(str(f)).load().train
    assert ds.attrs["altitude_source"] == "standard_atmosphere"
    np.testing.assert_allclose(ds["z"].values, standard_atmosphere_altitude([12500.0, 10000.0, 1000.0]))
    assert ds["z"].values[1] == pytest.approx(16_180.0, abs=5.0)
    assert ds["z"].values[2] == pytest.approx(31_055.0, abs=10.0)


def test_cell_volumes_integrate_to_the_spherical_domain_volume(current):
    ds = current.train
    g = Grid.from_dataset(ds)
    phi1, phi2 = np.deg2rad(48.0), np.deg2rad(50.0)
    exact = R_EARTH**2 * (np.sin(phi2) - np.sin(phi1)) * np.deg2rad(2.0) * (ds["z"].values[-1] - ds["z"].values[0])
    # trapezoid in latitude on a 0.5 degree step: relative error ~ h^2/12 ~ 6e-6
    assert g.volume == pytest.approx(exact, rel=2e-5)
    assert float(g.integrate(np.ones(g.shape))) == pytest.approx(exact, rel=2e-5)
    # the flat box of the projected coordinates would be off by about 1e-4 here (cos(lat) vs cos(lat0))
    flat = np.ptp(g.x) * np.ptp(g.y) * np.ptp(g.z)
    assert abs(flat / exact - 1) > 5 * abs(g.volume / exact - 1)
    # the levels are not uniform: the weights follow the true layer thicknesses
    assert np.ptp(np.diff(g.z)) > 1000.0


def test_derivatives_exact_for_linear_fields_on_the_nonuniform_grid(current):
    g = Grid.from_dataset(current.train)
    Z, Y, X = np.meshgrid(g.z, g.y, g.x, indexing="ij")
    f = 3.0 + 2e-3 * Z - 5e-5 * Y + 7e-5 * X
    np.testing.assert_allclose(g.diff(f, "z"), 2e-3, rtol=1e-10)
    np.testing.assert_allclose(g.diff(f, "y"), -5e-5, rtol=1e-10)
    np.testing.assert_allclose(g.diff(f, "x"), 7e-5, rtol=1e-10)
    np.testing.assert_allclose(g.diff(1e-7 * Z**2, "z"), 2e-7 * Z, rtol=1e-9)  # and quadratics
    assert not g.is_spectral("z") and not g.periodic


def test_segments_follow_the_days(files, current):
    tr, te = current.train, current.test
    assert [s.stop - s.start for s in segments(tr)] == [len(HOURS), len(HOURS)]
    np.testing.assert_array_equal(tr["segment"].values, [0] * 6 + [1] * 6)
    assert len(segments(te)) == 1 and te["time"].values[0] == 0.0
    assert tr["time"].values[6] == 7 * 86400.0  # 2023-01-17 00 UTC is 7 days after 01-10 00 UTC
    assert current.dt_s == 3600.0
    # one file per day, given as a glob, gives the same spans
    days = write_days(files["folder"] / "days", DATES)
    per_day = ERA5Source(str(files["folder"] / "days" / "*.nc")).load()
    np.testing.assert_array_equal(per_day.train["segment"].values, tr["segment"].values)
    np.testing.assert_array_equal(per_day.train["time"].values, tr["time"].values)
    assert len(days) == 3 and per_day.train.attrs["files"].count(".nc") == 2


def test_vertical_wind_converted_with_temperature(current):
    truth = fields()
    p = np.array(LEVELS, float)[None, :, None, None] * 100.0
    w = -truth["w"] * R_D * truth["t"] / (p * G0)
    w = w[:12, ::-1, ::-1, :]
    np.testing.assert_allclose(current.train["w"].values, w, rtol=2e-3, atol=2e-5)
    assert 1e-3 < np.abs(current.train["w"].values).max() < 0.1  # cm/s, not Pa/s


def test_vertical_wind_dropped_without_temperature(tmp_path, caplog):
    f = write_era5(tmp_path / "not.nc", variables=("u", "v", "w", "z"))
    with caplog.at_level(logging.INFO, logger="romexp.data.era5"):
        data = ERA5Source(str(f)).load()
    assert "w" not in data.train and "u" in data.train
    assert any("dropped" in r.message and "temperature" in r.message for r in caplog.records)


def test_subsetting_and_split_by_dates(files):
    src = ERA5Source(
        str(files["current"]),
        area=[49.5, -81.5, 48.5, -80.5],
        levels_hpa=[125, 30, 10],
        hours=[0, 1, 2, 3],
        train_dates=["2023-01-10", "2023-02-03"],
        test_dates=["2023-01-17"],
    )
    d = src.load()
    assert d.train.sizes == {"time": 8, "z": 3, "y": 3, "x": 3}
    np.testing.assert_array_equal(d.train["lat"].values, [48.5, 49.0, 49.5])
    np.testing.assert_array_equal(d.train["pressure"].values, [12500.0, 3000.0, 1000.0])
    assert d.train.attrs["dates"] == "2023-01-10,2023-02-03" and d.test.attrs["dates"] == "2023-01-17"
    assert d.test.attrs["t0"] == "2023-01-17T00:00:00" and d.test.sizes["time"] == 4
    # default: the last date is the test day
    d2 = ERA5Source(str(files["current"]), test_dates=["2023-01-10"]).load()
    assert d2.train.attrs["dates"] == "2023-01-17,2023-02-03"


def test_paper_area_on_a_global_0_360_file(tmp_path):
    lon = tuple(np.arange(276.0, 282.01, 0.5))  # 84 W .. 78 W as 0..360
    lat = tuple(np.arange(51.0, 46.99, -0.5))
    f = write_era5(tmp_path / "g.nc", lat=lat, lon=lon)
    d = ERA5Source(str(f), area=[50, -82, 48, -80]).load()
    np.testing.assert_allclose(d.train["lon"].values, np.arange(-82.0, -79.99, 0.5))
    assert d.train.attrs["lon0"] == -81.0 and d.train.attrs["lat0"] == 49.0


# -- bad data -----------------------------------------------------------------------------------


def _swap_lat(ds):
    lat = ds["latitude"].values.copy()
    lat[[1, 2]] = lat[[2, 1]]
    return ds.assign_coords(latitude=("latitude", lat, ds["latitude"].attrs))


def _nan(ds):
    ds["u"].values[2, 1, 3, 0] = np.nan
    return ds


def _units(var, units):
    def f(ds):
        ds[var].attrs["units"] = units
        return ds

    return f


@pytest.mark.parametrize(
    "kw, src_kw, pattern",
    [
        (
            dict(variables=("u", "w", "t", "z")),
            {},
            r"bad\.nc: variable 'v': missing \(the file has \['t', 'u', 'w', 'z'\]\)",
        ),
        (
            dict(mutate=_nan, pack=False),
            {},
            r"bad\.nc: variable 'u': has 1 NaN or missing value\(s\) in the selected "
            r"domain \(first at time 2023-01-10T02:00, 70 hPa, lat 48\.5, lon -82\)",
        ),
        (dict(mutate=_nan, pack=True), {}, r"bad\.nc: variable 'u': has 1 NaN"),
        (
            dict(mutate=_swap_lat),
            {},
            r"bad\.nc: variable 'latitude': coordinate is not monotonic \(index 1: 49\.0 then 49\.5\)",
        ),
        (
            dict(dates=("2023-01-10",), hours=(5,)),
            {},
            r"bad\.nc: variable 'valid_time': a single time step \(2023-01-10T05:00\)",
        ),
        (
            {},
            dict(check_radius_km=80.0),
            r"bad\.nc: variable 'longitude': the domain .* is 146 km x 222 km: its half-width "
            r"73 km is not larger than scenario\.radius_km=80",
        ),
        (
            dict(mutate=_units("pressure_level", "K")),
            {},
            r"bad\.nc: variable 'pressure_level': pressure coordinate has "
            r"units 'K'; expected hPa \(millibars\) or Pa",
        ),
        (dict(mutate=_units("u", "km h**-1")), {}, r"bad\.nc: variable 'u': has units 'km h\*\*-1'; expected"),
        (
            {},
            dict(levels_hpa=[10, 20, 30]),
            r"bad\.nc: variable 'pressure_level': pressure level 20 hPa requested by "
            r"data\.levels_hpa is not in the file",
        ),
        (
            {},
            dict(check_altitudes_km=[None, 34.0]),
            r"the scenario altitude=34: outside the data's altitudes, .* km \(levels .* hPa, .*bad\.nc\)",
        ),
        (
            {},
            dict(test_dates=["2023-05-01"]),
            r"bad\.nc: variable 'time': data\.test_dates \['2023-05-01'\] not in the files",
        ),
    ],
)
def test_bad_data_gives_a_clear_error(tmp_path, kw, src_kw, pattern):
    f = write_era5(tmp_path / "bad.nc", **kw)
    with pytest.raises(ERA5Error, match=pattern) as info:
        ERA5Source(str(f), **src_kw).load()
    assert isinstance(info.value, DatasetError)


def test_pressure_in_pa_is_converted(tmp_path):
    def to_pa(ds):
        return ds.assign_coords(pressure_level=("pressure_level", ds["pressure_level"].values * 100.0, {"units": "Pa"}))

    d = ERA5Source(str(write_era5(tmp_path / "pa.nc", mutate=to_pa))).load()
    np.testing.assert_array_equal(d.train["pressure"].values, [12500.0, 7000.0, 3000.0, 1000.0])


def test_files_errors(tmp_path):
    with pytest.raises(ERA5Error, match="matches no file"):
        ERA5Source(str(tmp_path / "none" / "*.nc")).load()
    a = write_era5(tmp_path / "a.nc", dates=("2023-01-10",))
    b = write_era5(tmp_path / "b.nc", dates=("2023-01-10", "2023-01-11"))
    with pytest.raises(ERA5Error, match=r"a\.nc and .*b\.nc: variable 'time': 2023-01-10T00:00 appears twice"):
        ERA5Source([str(a), str(b)]).load()
    c = write_era5(tmp_path / "c.nc", dates=("2023-01-12",), lat=LAT[:4])
    with pytest.raises(ERA5Error, match=r"c\.nc: variable 'latitude': coordinate differs from .*a\.nc"):
        ERA5Source([str(a), str(c)]).load()
    z = tmp_path / "z.nc"
    z.write_bytes(b"PK\x03\x04 not really")
    with pytest.raises(ERA5Error, match=r"z\.nc: is a zip archive"):
        ERA5Source(str(z)).load()
    with pytest.raises(ERA5Error, match=r"data\.area"):
        ERA5Source(str(a), area=[48, -82, 50, -80])


# -- the whole pipeline on an ERA5-format file -------------------------------------------------


def test_closed_loop_on_an_era5_file(files):
    from romexp.estimators.ekf import EKFEstimator
    from romexp.planners import SQPPlanner
    from romexp.rom.galerkin import PODGalerkin
    from romexp.sim import Scenario, run_closed_loop

    data = ERA5Source(str(files["current"]), check_radius_km=30.0, check_altitudes_km=[22.0]).load()
    model = PODGalerkin(n_modes=4).fit(data.train)
    assert model.basis_.components == ("u", "v", "w")
    np.testing.assert_array_equal(model.viscosity_, [5e3, 5e3, 1.0])  # from the source's attributes
    sc = Scenario(duration_h=1.0, dt_min=10.0, radius_km=30.0, start_alt_km=22.0, n_sensors=3)
    res = run_closed_loop(data, model, EKFEstimator(), SQPPlanner(horizon_h=1.0, n_starts=1, max_iter=10), sc)
    assert res.x.shape == (7, 3) and np.all(np.isfinite(res.x)) and np.all(np.isfinite(res.field_rmse))
    assert res.success.all()
    np.testing.assert_allclose(res.x[0, :2], [-0.3 * 72_950.44, 0.2 * 111_194.93], atol=1.0)  # default start
    z_lo, z_hi = data.train["z"].values[[0, -1]]
    assert np.all((res.x[:, 2] >= z_lo - 1e-6) & (res.x[:, 2] <= z_hi + 1e-6))
    drift = np.linalg.norm(res.x[-1, :2] - res.x[0, :2])
    assert 10e3 < drift < 150e3  # one hour in a 10-30 m/s stratospheric wind


def _compose(overrides):
    from pathlib import Path

    from hydra import compose, initialize_config_dir

    conf = str(Path(__file__).resolve().parents[2] / "romexp" / "conf")
    with initialize_config_dir(config_dir=conf, version_base="1.3"):
        return compose("config", overrides=overrides)


def test_data_era5_without_paths_is_a_clear_config_error():
    from romexp.experiment import ConfigError, build

    cfg = _compose(["data=era5", "~planner", "tracking=none"])  # data is built first
    with pytest.raises(
        ConfigError, match=r"^data \(romexp\.data\.era5\.ERA5Source\): Missing mandatory value: data\.paths"
    ):
        build(cfg)


def test_paper_preset(tmp_path):
    from hydra.utils import instantiate

    from romexp.data.era5 import PAPER_AREA, PAPER_LEVELS_HPA

    f = write_era5(
        tmp_path / "paper.nc",
        levels=PAPER_LEVELS_HPA,
        lat=tuple(np.arange(50.0, 47.99, -0.25)),
        lon=tuple(np.arange(-82.0, -79.99, 0.25)),
        hours=tuple(range(4)),
    )
    cfg = _compose(["experiment=paper_era5", f"data.paths={f}", "~planner", "tracking=none"])
    src = instantiate(cfg.data, _convert_="all")
    sc = instantiate(cfg.scenario, _convert_="all")
    assert isinstance(src, ERA5Source) and src.area == PAPER_AREA and src.levels_hpa == PAPER_LEVELS_HPA
    assert src.check_radius_km == 50.0
    assert src.check_altitudes_km == {"alt_min_km": None, "alt_max_km": None, "start_alt_km": 22.0}
    assert (sc.radius_km, sc.duration_h, sc.dt_min, sc.n_sensors, sc.agent_is_sensor) == (50.0, 24.0, 10.0, 7, True)
    data = src.load()
    assert data.train.sizes == {"time": 8, "z": 7, "y": 9, "x": 9}
    g = Grid.from_dataset(data.train)
    sc.check_domain(g)  # start, target, sensors inside the 146 km x 222 km box
    assert np.ptp(g.x) / 1e3 == pytest.approx(145.9, abs=0.1) and np.ptp(g.y) / 1e3 == pytest.approx(222.4, abs=0.1)
    assert np.linalg.norm(sc.start(g)[:2] - sc.target()) > sc.radius_km * 1e3
    assert len(sc.sensor_positions(g)) + 1 == 8


def test_legacy_expver_dimension_is_merged(tmp_path, files):
    def split_expver(ds):
        late = ds["time"] >= ds["time"].values[9]  # ERA5T (expver 5) for the last times
        era5 = ds.where(~late)
        era5t = ds.where(late)
        return xr.concat([era5, era5t], dim=xr.DataArray([1, 5], dims="expver", name="expver"))

    f = write_era5(tmp_path / "expver.nc", "legacy", mutate=split_expver)
    with netCDF4.Dataset(f) as nc:
        assert "expver" in nc.dimensions
    d = ERA5Source(str(f)).load()
    ref = ERA5Source(str(files["legacy"])).load()
    np.testing.assert_allclose(d.train["u"].values, ref.train["u"].values, atol=1e-3)
    np.testing.assert_allclose(d.test["v"].values, ref.test["v"].values, atol=1e-3)


def test_one_level_is_refused(tmp_path):
    with pytest.raises(ERA5Error, match=r"one\.nc: variable 'level': 1 pressure level\(s\) selected"):
        ERA5Source(str(write_era5(tmp_path / "one.nc", "legacy", levels=(50,)))).load()
