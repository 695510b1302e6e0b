"""``trajectory.nc``: one closed loop as a CF-1.10 trajectory (``featureType = "trajectory"``).

Dimensions ``step_state`` (the K + 1 states, after each step and the start) and ``step`` (the K
steps, each from state k to k + 1). Coordinates: ``time`` (states) and ``time_step`` (the start
of each step) as CF times, ``seconds since`` the test span's first time (``attrs['t0']`` of the
data: a calendar date for ERA5 and strato data; for the built-in Navier-Stokes wind, which has
none, a nominal 2000-01-01 00:00 UTC, said in the variable's ``comment``); for geographic data
``lat``/``lon`` of every state (degrees north/east, the inverse of the data's local
equirectangular projection about ``lat0``, ``lon0``) and ``altitude``. Every variable has
``units``, ``long_name`` and, where CF has one, ``standard_name``; the station (target x, y and
its lat/lon, the radius) are global attributes. The variable names of earlier files are kept
(``x``, ``y``, ``z``, ``t_state``, ``u_z``, ``wind_true_u``, ...), so old readers still work.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import xarray as xr

from romexp.data.era5_geometry import R_EARTH

if TYPE_CHECKING:
    from romexp.sim.result import ClosedLoopResult

NOMINAL_T0 = "2000-01-01T00:00:00"


def frame_of(test: xr.Dataset) -> dict[str, Any]:
    """What places the loop on Earth and in time: {t0, lat0, lon0} from the data's attributes
    (``lat0``/``lon0`` only for geographic data)."""
    a = test.attrs
    out: dict[str, Any] = {"t0": None}
    if a.get("t0"):
        try:  # a calendar time (ERA5, strato); the built-in wind's t0 is a description
            out["t0"] = np.datetime_as_string(np.datetime64(str(a["t0"]), "s"), unit="s")
        except ValueError:
            out["t0_description"] = str(a["t0"])
    if "lat0" in a and "lon0" in a:
        out["lat0"], out["lon0"] = float(a["lat0"]), float(a["lon0"])
    return out


def to_latlon(x: np.ndarray, y: np.ndarray, lat0: float, lon0: float) -> tuple[np.ndarray, np.ndarray]:
    """(lat, lon) degrees of (x, y) m: the inverse of ``era5_geometry.project`` about (lat0, lon0)."""
    lat = lat0 + np.rad2deg(np.asarray(y, float) / R_EARTH)
    lon = lon0 + np.rad2deg(np.asarray(x, float) / (R_EARTH * np.cos(np.deg2rad(lat0))))
    return lat, lon


def _cf_time(seconds: np.ndarray, t0: str | None, what: str, about: str = "") -> tuple[np.ndarray, dict[str, str]]:
    ref = (t0 or NOMINAL_T0).replace("T", " ")
    attrs = {
        "standard_name": "time",
        "long_name": what,
        "units": f"seconds since {ref}",
        "calendar": "standard",
        "axis": "T",
    }
    if t0 is None:
        attrs["comment"] = "model time of a wind without calendar dates: the reference is nominal" + (
            f" ({about})" if about else ""
        )
    return np.asarray(seconds, float), attrs


def trajectory_dataset(r: ClosedLoopResult) -> xr.Dataset:
    """The CF dataset of a closed loop (module docstring)."""
    frame = r.frame or {}
    t0 = frame.get("t0")
    K = r.u.size
    ms = "m s-1"
    state: dict[str, tuple[str, Any, dict[str, Any]]] = {
        "x": ("step_state", r.x[:, 0], {"units": "m", "long_name": "eastward position from the data's centre"}),
        "y": ("step_state", r.x[:, 1], {"units": "m", "long_name": "northward position from the data's centre"}),
        "z": (
            "step_state",
            r.x[:, 2],
            {"units": "m", "long_name": "altitude of the agent", "standard_name": "altitude", "positive": "up"},
        ),
        "t_state": ("step_state", r.t, {"units": "s", "long_name": "time of the state, seconds since t0"}),
        "in_domain": (
            "step_state",
            r.in_domain.astype("i1"),
            {"long_name": "state inside the data box (1) or outside (0)", "flag_values": np.array([0, 1], "i1")},
        ),
        "distance_to_target": (
            "step_state",
            np.linalg.norm(r.x[:, :2] - r.target[None], axis=1),
            {"units": "m", "long_name": "horizontal distance to the target"},
        ),
    }
    step: dict[str, tuple[str, Any, dict[str, Any]]] = {
        "u_z": ("step", r.u, {"units": ms, "long_name": "applied vertical speed command of the agent"}),
        "wind_true_u": (
            "step",
            r.v_true[:, 0],
            {"units": ms, "long_name": "true eastward wind at the agent", "standard_name": "eastward_wind"},
        ),
        "wind_true_v": (
            "step",
            r.v_true[:, 1],
            {"units": ms, "long_name": "true northward wind at the agent", "standard_name": "northward_wind"},
        ),
        "wind_pred_u": ("step", r.v_pred[:, 0], {"units": ms, "long_name": "estimated eastward wind at the agent"}),
        "wind_pred_v": ("step", r.v_pred[:, 1], {"units": ms, "long_name": "estimated northward wind at the agent"}),
        "field_rmse": (
            "step",
            r.field_rmse,
            {"units": ms, "long_name": "RMS error of the estimated horizontal wind field"},
        ),
        "solve_time": ("step", r.solve_time, {"units": "s", "long_name": "planner wall time of the step"}),
        "success": (
            "step",
            r.success.astype("i1"),
            {
                "long_name": "the plan succeeded (1) or the fallback was applied (0)",
                "flag_values": np.array([0, 1], "i1"),
            },
        ),
    }
    about = str(frame.get("t0_description", ""))
    t_val, t_attrs = _cf_time(r.t, t0, "time of the state", about)
    s_val, s_attrs = _cf_time(r.t[:K], t0, "start time of the step", about)
    coords: dict[str, tuple[str, Any, dict[str, Any]]] = {
        "time": ("step_state", t_val, t_attrs),
        "time_step": ("step", s_val, s_attrs),
        "step_state": ("step_state", np.arange(r.t.size), {"long_name": "state index (0: the start)"}),
        "step": ("step", np.arange(K), {"long_name": "step index"}),
        "altitude": (
            "step_state",
            r.x[:, 2],
            {
                "units": "m",
                "standard_name": "altitude",
                "long_name": "altitude of the agent",
                "positive": "up",
                "axis": "Z",
            },
        ),
    }
    attrs: dict[str, Any] = {
        "Conventions": "CF-1.10",
        "featureType": "trajectory",
        "title": "romexp closed loop: the agent's path, commands and wind estimates",
        "target_x": float(r.target[0]),
        "target_y": float(r.target[1]),
        "radius_m": float(r.radius),
        "target_x_units": "m",
        "target_y_units": "m",
        "time_reference": t0 or NOMINAL_T0,
    }
    if "lat0" in frame:
        lat, lon = to_latlon(r.x[:, 0], r.x[:, 1], frame["lat0"], frame["lon0"])
        coords["lat"] = (
            "step_state",
            lat,
            {"units": "degrees_north", "standard_name": "latitude", "long_name": "latitude of the agent"},
        )
        coords["lon"] = (
            "step_state",
            lon,
            {"units": "degrees_east", "standard_name": "longitude", "long_name": "longitude of the agent"},
        )
        tlat, tlon = to_latlon(r.target[:1], r.target[1:2], frame["lat0"], frame["lon0"])
        attrs.update(
            target_lat=float(tlat[0]),
            target_lon=float(tlon[0]),
            lat0=frame["lat0"],
            lon0=frame["lon0"],
            projection="local equirectangular about lat0, lon0: x = R cos(lat0) (lon - lon0), y = R (lat - lat0)",
        )
    traj = {"trajectory": ((), np.int32(0), {"cf_role": "trajectory_id", "long_name": "closed-loop run"})}
    # xarray writes each variable's CF "coordinates" attribute (time, lat, lon, altitude) itself
    return xr.Dataset({**traj, **state, **step}, coords=coords, attrs=attrs)
