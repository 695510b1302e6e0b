"""Real NWP files (issue 11): gh in gpm, w with NaN aloft, other dim names, one analysis time,
a steady wind, too small a box. Each test writes its own small files (era5_files)."""

from __future__ import annotations

import numpy as np
import pytest

from helpers.era5_files import DATES, LEVELS, Z_OFFSET_M, fields, write_era5
from romexp.data.era5 import G0, ERA5Error, ERA5Source, standard_atmosphere_altitude

ISA_Z = standard_atmosphere_altitude(np.array(sorted(LEVELS, reverse=True)) * 100.0) + Z_OFFSET_M


def _to_gh(units):
    def f(ds):
        gh = ds["z"] / G0
        gh.attrs = {} if units is None else {"units": units, "long_name": "Geopotential height"}
        return ds.drop_vars("z").assign(gh=gh)

    return f


@pytest.mark.parametrize("units", ["gpm", "m", None])
def test_geopotential_height_in_gpm_is_not_divided_by_g(tmp_path, units):
    f = write_era5(tmp_path / "gh.nc", mutate=_to_gh(units), pack=False)
    ds = ERA5Source(str(f), check_altitudes_km=[22.0]).load().train
    assert ds.attrs["altitude_source"] == "geopotential"
    np.testing.assert_allclose(ds["z"].values, ISA_Z, atol=0.5)  # 16-31 km, not 1.6-3.1 km
    # the geopotential (m2 s-2) of the same file is divided by g: the same altitudes
    ref = ERA5Source(str(write_era5(tmp_path / "z.nc", pack=False))).load().train
    np.testing.assert_allclose(ds["z"].values, ref["z"].values, rtol=1e-6)


def _nan_w_aloft(ds):
    p = ds["pressure_level"].values
    ds["w"].values[:, p < 100] = np.nan  # NaN above 100 hPa, as in GFS files
    return ds


def test_w_with_nan_aloft_is_not_read_without_vertical_wind(tmp_path):
    f = write_era5(tmp_path / "wnan.nc", mutate=_nan_w_aloft, pack=False)
    data = ERA5Source(str(f), vertical_wind=False).load()
    assert "w" not in data.train and "w" not in data.test
    np.testing.assert_allclose(data.train["u"].values, fields()["u"][:12, ::-1, ::-1], atol=1e-5)
    with pytest.raises(ERA5Error, match=r"wnan\.nc: variable 'w': has \d+ NaN .*set data\.vertical_wind=false"):
        ERA5Source(str(f), vertical_wind=True).load()


def test_level_dimension_named_pressure(tmp_path):
    f = write_era5(tmp_path / "p.nc", mutate=lambda ds: ds.rename(pressure_level="pressure"))
    ref = write_era5(tmp_path / "ref.nc")
    a, b = ERA5Source(str(f)).load(), ERA5Source(str(ref)).load()
    np.testing.assert_array_equal(a.train["pressure"].values, [12500.0, 7000.0, 3000.0, 1000.0])
    np.testing.assert_array_equal(a.train["u"].values, b.train["u"].values)


def _single_time_files(folder, dates, hours):
    """One file per analysis time, each with a scalar valid_time (as NWP analyses come)."""
    folder.mkdir(exist_ok=True)
    out = []
    for i, d in enumerate(dates):
        for h in hours:

            def one(ds, h=h):
                return ds.isel(valid_time=h)  # keeps valid_time as a scalar coordinate

            out.append(
                write_era5(folder / f"an_{d}_{h:02d}.nc", dates=(d,), hours=tuple(range(h + 1)), seed=i, mutate=one)
            )
    return out


def test_scalar_valid_time_files_are_joined(tmp_path):
    files = _single_time_files(tmp_path / "an", DATES[:2], (0, 1, 2))
    import xarray as xr

    with xr.open_dataset(files[0]) as raw:
        assert raw["valid_time"].ndim == 0 and "valid_time" not in raw.dims
    data = ERA5Source(files).load()
    assert data.train.sizes["time"] == 3 and data.test.sizes["time"] == 3
    np.testing.assert_array_equal(data.train["time"].values, [0.0, 3600.0, 7200.0])
    np.testing.assert_allclose(
        data.test["u"].values[2], fields(dates=(DATES[1],), seed=1)["u"][2, ::-1, ::-1], atol=2e-3
    )


def test_one_analysis_as_a_steady_test_wind(tmp_path):
    train = write_era5(tmp_path / "train.nc", dates=DATES[:2])
    an = _single_time_files(tmp_path / "an", DATES[2:], (0,))
    data = ERA5Source([str(train), *map(str, an)], steady=True, check_duration_h=3.5).load()
    te = data.test
    assert te.attrs["steady"] == 1 and te.attrs["t0"] == f"{DATES[2]}T00:00:00"
    np.testing.assert_array_equal(te["time"].values, [0.0, 3600.0, 7200.0, 10800.0, 12600.0])  # to 3.5 h
    assert np.all(te["u"].values == te["u"].values[:1]) and data.train.sizes["time"] == 12
    np.testing.assert_allclose(te["u"].values[0], fields(dates=(DATES[2],), seed=0)["u"][0, ::-1, ::-1], atol=2e-3)
    # one time and nothing else: nothing to train on, one clear line
    with pytest.raises(ERA5Error, match=r"data\.steady=true: the files hold one time \(2023-02-03 00:00\).*add files"):
        ERA5Source(str(an[0]), steady=True, check_duration_h=3.0).load()
    with pytest.raises(ERA5Error, match=r"a single time step .*or set data\.steady=true"):
        ERA5Source(str(an[0])).load()
    with pytest.raises(ERA5Error, match=r"data\.steady=true .*set data\.check_duration_h"):
        ERA5Source(str(an[0]), steady=True)


def test_oracle_planner_on_a_steady_test_field(tmp_path):
    from romexp.planners import SQPPlanner
    from romexp.rom.persistence import Persistence
    from romexp.sim import Scenario
    from romexp.sim.step import planning_context

    f = write_era5(tmp_path / "s.nc")
    data = ERA5Source(str(f), steady=True, check_duration_h=2.0).load()
    model = Persistence(n_modes=2).fit(data.train)
    sc = Scenario(duration_h=2.0, dt_min=30.0, radius_km=30.0, start_alt_km=22.0)
    planner = SQPPlanner(horizon_h=1.0, n_starts=1, max_iter=10, wind="truth")
    planner.setup(planning_context(model, sc, planner.horizon_steps(sc.dt), data.test))  # raised before
    truth = np.stack([data.test["u"].values[0], data.test["v"].values[0]])
    tw = planner.truth_
    np.testing.assert_array_equal(tw.basis.reconstruct(tw.at(900.0, planner.dt, planner.N)[0]), truth)
    assert np.all(tw.at(0.0, planner.dt, planner.N) == 0.0)
    x0 = np.array([-20e3, 10e3, 22e3])
    res = planner.plan(x0, 0.0, np.zeros((planner.N + 1, model.basis_.n_modes)))
    assert res.success and np.all(np.isfinite(res.x))
    # the same plan as the general (POD) path on a truth that differs from it by 1e-6 m/s
    te2 = data.test.copy(deep=True)
    te2["u"].values[-1] += 1e-6 * np.random.default_rng(0).standard_normal(te2["u"].shape[1:])
    other = SQPPlanner(horizon_h=1.0, n_starts=1, max_iter=10, wind="truth")
    other.setup(planning_context(model, sc, other.horizon_steps(sc.dt), te2))
    assert other.truth_.basis.n_modes >= 1 and np.abs(other.truth_.basis.modes).max() > 0
    res2 = other.plan(x0, 0.0, np.zeros((other.N + 1, model.basis_.n_modes)))
    np.testing.assert_allclose(res.x, res2.x, atol=1.0)
    np.testing.assert_allclose(res.u, res2.u, atol=1e-4)


def test_two_points_per_axis_refused_before_the_model(tmp_path):
    f = write_era5(tmp_path / "box.nc")
    with pytest.raises(
        ERA5Error,
        match=r"box\.nc: variable 'latitude': the area .* keeps 2 latitude point\(s\) .*"
        r"at least 3 are needed .*widen data\.area",
    ):
        ERA5Source(str(f), area=[49.5, -82.0, 49.0, -80.0]).load()
    with pytest.raises(ERA5Error, match=r"data\.levels_hpa=\[10, 30\]: at least 3 distinct levels"):
        ERA5Source(str(f), levels_hpa=[10, 30])
    two = write_era5(tmp_path / "two.nc", levels=(10, 70))
    with pytest.raises(
        ERA5Error,
        match=r"two\.nc: variable 'pressure_level': 2 pressure level\(s\) selected; at least "
        r"3 are needed .*change data\.levels_hpa",
    ):
        ERA5Source(str(two)).load()
    lon2 = write_era5(tmp_path / "lon2.nc", lon=(-81.5, -81.0))
    with pytest.raises(ERA5Error, match=r"lon2\.nc: variable 'longitude': 2 longitude\(s\) selected.*data\.area"):
        ERA5Source(str(lon2)).load()
