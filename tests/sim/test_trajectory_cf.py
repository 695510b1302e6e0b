"""trajectory.nc as a CF trajectory (romexp.sim.trajectory): a time coordinate, lat/lon for
geographic data, standard and long names, units, the station as attributes; an xarray user puts
the path on a map without knowing romexp's conventions."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from romexp.data.era5_geometry import project
from romexp.sim.loop import ClosedLoopResult
from romexp.sim.trajectory import to_latlon, trajectory_dataset


def _result(frame):
    K = 6
    x = np.column_stack([np.linspace(-60e3, 10e3, K + 1), np.linspace(40e3, -5e3, K + 1), np.full(K + 1, 17e3)])
    return ClosedLoopResult(
        t=np.arange(K + 1) * 600.0,
        x=x,
        u=np.linspace(-0.5, 0.5, K),
        v_true=np.ones((K, 3)),
        v_pred=np.ones((K, 3)) * 0.9,
        field_rmse=np.linspace(1, 2, K),
        solve_time=np.full(K, 0.01),
        success=np.ones(K, bool),
        in_domain=np.ones(K + 1, bool),
        a_hat=np.zeros((K, 1)),
        a_true=np.zeros((K, 1)),
        target=np.array([5e3, -2e3]),
        radius=50e3,
        u_max=1.0,
        frame=frame,
    )


def test_latlon_inverts_the_datas_projection():
    lat, lon = np.array([48.1, 49.0, 50.3]), np.array([-82.0, -81.0, -79.5])
    x, _ = project(49.0, lon, 49.0, -81.0)
    _, y = project(lat, -81.0, 49.0, -81.0)
    la, lo = to_latlon(x, y, 49.0, -81.0)
    np.testing.assert_allclose(la, lat, atol=1e-9)
    np.testing.assert_allclose(lo, lon, atol=1e-9)


def test_geographic_trajectory_opens_with_times_and_lat_lon_and_plots(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    r = _result({"t0": "2024-01-31T00:00:00", "lat0": 49.0, "lon0": -81.0})
    path = tmp_path / "trajectory.nc"
    trajectory_dataset(r).to_netcdf(path)
    with xr.open_dataset(path) as ds:
        assert ds.attrs["Conventions"].startswith("CF-") and ds.attrs["featureType"] == "trajectory"
        assert ds["trajectory"].attrs["cf_role"] == "trajectory_id"
        # the time coordinate decodes to calendar times from the data's t0
        assert np.issubdtype(ds["time"].dtype, np.datetime64)
        assert ds["time"].values[0] == np.datetime64("2024-01-31T00:00:00")
        assert ds["time"].values[-1] == np.datetime64("2024-01-31T01:00:00")
        assert ds["time"].attrs["standard_name"] == "time" and ds["time_step"].size == r.u.size
        # lat/lon of every state, CF names and units
        assert ds["lat"].attrs == {
            "units": "degrees_north",
            "standard_name": "latitude",
            "long_name": "latitude of the agent",
        }
        assert ds["lon"].attrs["units"] == "degrees_east" and ds["lon"].attrs["standard_name"] == "longitude"
        lat, lon = to_latlon(r.x[:, 0], r.x[:, 1], 49.0, -81.0)
        np.testing.assert_allclose(ds["lat"].values, lat)
        np.testing.assert_allclose(ds["lon"].values, lon)
        assert 48.5 < ds["lat"].values[0] < 49.5 and -82 < ds["lon"].values[0] < -81  # 60 km W, 40 km N
        assert ds["altitude"].attrs["standard_name"] == "altitude" and ds["altitude"].attrs["positive"] == "up"
        assert ds["wind_true_u"].attrs["standard_name"] == "eastward_wind"
        for name, var in ds.variables.items():
            if name not in ("trajectory", "step", "step_state"):
                assert "long_name" in var.attrs, name
                assert "units" in var.attrs or "flag_values" in var.attrs or name in ("time", "time_step"), name
        # state variables carry their CF coordinates
        assert set(ds["z"].coords) >= {"time", "lat", "lon", "altitude"}
        # the station as attributes
        assert ds.attrs["radius_m"] == 50e3 and (ds.attrs["target_x"], ds.attrs["target_y"]) == (5e3, -2e3)
        tlat, tlon = to_latlon(np.array([5e3]), np.array([-2e3]), 49.0, -81.0)
        assert ds.attrs["target_lat"] == pytest.approx(tlat[0]) and ds.attrs["target_lon"] == pytest.approx(tlon[0])
        # the path on lat/lon, the target marked, as a cartopy-less user would draw it
        fig, ax = plt.subplots()
        (line,) = ax.plot(ds["lon"], ds["lat"])
        ax.plot(ds.attrs["target_lon"], ds.attrs["target_lat"], "k*")
        ax.set_xlabel(f"longitude ({ds['lon'].attrs['units']})")
        fig.savefig(tmp_path / "path.png")
        plt.close(fig)
        np.testing.assert_allclose(line.get_ydata(), lat)
        # old readers' names are still there
        assert {"x", "y", "z", "t_state", "u_z", "wind_pred_u", "field_rmse", "success"} <= set(ds.variables)
    assert (tmp_path / "path.png").stat().st_size > 1000


def test_the_built_in_wind_has_no_lat_lon_and_a_nominal_time():
    from romexp.sim.trajectory import frame_of

    frame = frame_of(xr.Dataset(attrs={"t0": "navier_stokes simulation start + 504 h"}))
    assert frame == {"t0": None, "t0_description": "navier_stokes simulation start + 504 h"}
    assert frame_of(xr.Dataset(attrs={"t0": "2024-01-31T00:00:00", "lat0": 49.0, "lon0": -81.0}))["lat0"] == 49.0
    ds = trajectory_dataset(_result(frame))
    assert "lat" not in ds and "lon" not in ds
    assert ds["time"].attrs["units"] == "seconds since 2000-01-01 00:00:00" and "+ 504 h" in ds["time"].attrs["comment"]
    decoded = xr.decode_cf(ds)
    assert decoded["time"].values[1] == np.datetime64("2000-01-01T00:10:00")
