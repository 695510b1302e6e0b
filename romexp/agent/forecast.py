"""The navigator's forecast input: a user's Dataset checked and put on the model's grid.

Two layouts are accepted (``prepare_forecast``):
- contract: ``u``, ``v`` (the forecast; or ``forecast_u``, ``forecast_v`` when the Dataset also
  carries a truth, e.g. a romexp test span) on dims (time, z, y, x), m/s; coordinates ``time``
  in s, ``x`` east, ``y`` north, ``z`` altitude, all in m (``romexp.conventions``);
- ERA5 pressure levels, as the Copernicus data store (or ``romexp-era5``) delivers them: dims
  ``valid_time``/``time``, ``pressure_level``/``level`` (hPa or Pa), ``latitude``, ``longitude``
  (names and units as ``romexp.data.era5_read`` reads files). Converted as the ERA5 source
  converts files (``romexp.data.era5_geometry``): x, y by the local equirectangular projection
  about (lat0, lon0) (the training data's ``lat0``/``lon0`` when the model was fitted on ERA5
  data, else the forecast box's centre); altitude z = mean geopotential / g when ``z``
  (geopotential) is present, else the ICAO standard atmosphere of the level pressure; time in s
  since the first valid time.
The result is a contract Dataset with ``forecast_u``, ``forecast_v`` (``forecast_w``) on the
model's grid: interpolated there (``xarray.Dataset.interp``, linear) when the forecast's grid
differs. A forecast that does not cover the grid or the times [t0, t_end] is refused with one
line naming the argument ``forecast`` and what is missing.
"""

from __future__ import annotations

from typing import NoReturn

import numpy as np
import xarray as xr

from romexp.conventions import DIMS, KM
from romexp.data.contract import FORECAST_PREFIX, VELOCITY_UNITS, has_forecast
from romexp.data.era5_geometry import G0, project, standard_atmosphere_altitude
from romexp.data.era5_read import DIM_ALIASES, PRESSURE_UNITS, UNITS, VAR_ALIASES
from romexp.data.grid import Grid
from romexp.errors import ForecastError


def _fail(what: str) -> NoReturn:
    raise ForecastError(f"forecast: {what}")


def _find(ds: xr.Dataset, canon: str) -> str | None:
    return next((n for n in DIM_ALIASES[canon] if n in ds.dims), None)


def seconds_since_first(t) -> np.ndarray:
    """Times as seconds since the first: datetime64, datetimes with or without a time zone (BLE's
    forecasts carry one; aware ones are taken in UTC, naive ones as UTC), or numbers (s) as they are."""
    t = np.asarray(t)
    if t.dtype.kind == "O" and t.size and hasattr(t.flat[0], "year"):
        import pandas as pd

        t = np.asarray(pd.to_datetime(list(t.ravel()), utc=True).tz_convert(None).to_numpy()).reshape(t.shape)
    if t.dtype.kind == "M":
        return ((t - t[0]) / np.timedelta64(1, "s")).astype(float)
    try:
        return t.astype(float)
    except (TypeError, ValueError):
        _fail(f"time values of type {type(t.flat[0]).__name__} are neither datetimes nor seconds")


def is_era5_layout(ds: xr.Dataset) -> bool:
    return all(_find(ds, c) is not None for c in ("level", "latitude", "longitude"))


def era5_to_contract(
    ds: xr.Dataset, components: tuple[str, ...], origin: tuple[float, float] | None = None
) -> xr.Dataset:
    """An ERA5-layout forecast as a contract Dataset (``forecast_<c>``; module docstring)."""
    names = {c: _find(ds, c) for c in DIM_ALIASES}
    if names["time"] is None:
        _fail(f"ERA5 layout without a time dimension (looked for {DIM_ALIASES['time']}; dims {dict(ds.sizes)})")
    ds = ds.rename({v: k for k, v in names.items() if v != k})
    extra = [d for d in ds.dims if d not in DIM_ALIASES and ds.sizes[d] != 1]
    if extra:
        _fail(f"extra dimension(s) {extra} (an ensemble?); select one member first")
    ds = ds.isel({d: 0 for d in ds.dims if d not in DIM_ALIASES}, drop=True)
    if "w" in components:
        _fail(
            "the model uses the vertical wind w; an ERA5-layout forecast gives omega (Pa/s): convert it "
            "to w (m/s) and pass the contract layout, or fit a model on u and v"
        )
    out = {}
    for c in components:
        name = next((a for a in VAR_ALIASES[c] if a in ds.data_vars), None)
        if name is None:
            _fail(f"variable {c!r} missing (aliases {VAR_ALIASES[c]}; have {sorted(map(str, ds.data_vars))})")
        units = ds[name].attrs.get("units", "m s-1")
        if units not in UNITS[c]:
            _fail(f"variable {name!r} has units {units!r}; expected m/s (one of {sorted(UNITS[c])})")
        out[c] = ds[name].transpose("time", "level", "latitude", "longitude") * UNITS[c][units]
    punits = ds["level"].attrs.get("units")
    if punits not in PRESSURE_UNITS:
        _fail(f"pressure coordinate {names['level']!r} has units {punits!r}; expected hPa or Pa")
    p_pa = np.asarray(ds["level"].values, float) * PRESSURE_UNITS[punits]
    zname = next((a for a in VAR_ALIASES["z"] if a in ds.data_vars), None)
    if zname is not None:  # the ERA5 source's altitude: the mean geopotential height of each level
        factor = UNITS["z"].get(ds[zname].attrs.get("units", "m**2 s**-2"))
        if factor is None:
            _fail(f"variable {zname!r} has units {ds[zname].attrs.get('units')!r}; expected m2 s-2 or gpm")
        alt = ds[zname].mean([d for d in ds[zname].dims if d != "level"]).values * factor / G0
    else:
        alt = standard_atmosphere_altitude(p_pa)
    lat = np.asarray(ds["latitude"].values, float)
    lon = np.asarray(ds["longitude"].values, float)
    lat0, lon0 = origin if origin is not None else ((lat.min() + lat.max()) / 2, (lon.min() + lon.max()) / 2)
    lon = (lon - lon0 + 180.0) % 360.0 - 180.0 + lon0  # 0..360 or -180..180: around lon0 either way
    x, _ = project(lat0, lon, lat0, lon0)
    _, y = project(lat, lon0, lat0, lon0)
    ts = seconds_since_first(ds["time"].values)
    data = {FORECAST_PREFIX + c: (DIMS, np.asarray(a.values, float), {"units": "m s-1"}) for c, a in out.items()}
    res = xr.Dataset(
        data,
        coords={
            "time": ("time", ts, {"units": "s"}),
            "z": ("z", alt, {"units": "m"}),
            "y": ("y", y, {"units": "m"}),
            "x": ("x", x, {"units": "m"}),
        },
        attrs={"lat0": float(lat0), "lon0": float(lon0)},
    )
    return res.sortby(["time", "z", "y", "x"])


def contract_forecast(ds: xr.Dataset, components: tuple[str, ...]) -> xr.Dataset:
    """A contract-layout forecast as ``forecast_<c>`` variables (checked dims and units)."""
    prefix = FORECAST_PREFIX if has_forecast(ds) else ""
    data = {}
    for c in components:
        name = prefix + c
        if name not in ds.data_vars:
            _fail(
                f"variable {name!r} missing (have {sorted(map(str, ds.data_vars))}); the model needs "
                f"{list(components)} in m/s on dims {DIMS}"
            )
        da = ds[name]
        if set(da.dims) != set(DIMS):
            _fail(f"variable {name!r} has dims {da.dims}; expected {DIMS}")
        units = da.attrs.get("units", "m s-1")
        if units not in VELOCITY_UNITS:
            _fail(f"variable {name!r} has units {units!r}; expected m/s ({sorted(VELOCITY_UNITS)})")
        data[FORECAST_PREFIX + c] = da.transpose(*DIMS).astype(float)
    for d in DIMS:
        units = ds[d].attrs.get("units")
        want = "s" if d == "time" else "m"
        if ds[d].dtype.kind == "M" or (units is not None and units != want):
            _fail(
                f"coordinate {d!r} has units {units or ds[d].dtype!r}; expected {want} (convert it, e.g. km * {KM:g})"
            )
    out = xr.Dataset(data)
    return out.sortby(list(DIMS))


COVER_TOL = 1e-3
"""A forecast may fall short of the model's grid by this fraction of the grid's extent per axis
(e.g. altitudes of the same levels from another file's geopotential): held at its edge there."""


def _covers(have: np.ndarray, lo: float, hi: float) -> bool:
    tol = COVER_TOL * max(abs(hi - lo), 1.0)
    return have.size > 0 and have.min() <= lo + tol and have.max() >= hi - tol


def prepare_forecast(
    forecast,
    grid: Grid,
    components: tuple[str, ...],
    t0: float,
    t_end: float,
    origin: tuple[float, float] | None = None,
) -> xr.Dataset:
    """The forecast on ``grid`` as a contract Dataset covering [t0, t_end] (module docstring)."""
    if not isinstance(forecast, xr.Dataset):
        _fail(f"expected an xarray.Dataset, got {type(forecast).__name__}")
    if is_era5_layout(forecast):
        ds = era5_to_contract(forecast, components, origin)
    elif all(d in forecast.dims for d in DIMS):
        ds = contract_forecast(forecast, components)
    else:
        _fail(
            f"dims {dict(forecast.sizes)} are neither the contract layout {DIMS} (m, s) nor the ERA5 "
            "layout (time, pressure_level, latitude, longitude)"
        )
    for d in ("x", "y", "z"):
        have, need = np.asarray(ds[d].values, float) / KM, grid.coord(d) / KM
        if not _covers(have, need[0], need[-1]):
            _fail(
                f"covers {d} [{have.min():.6g}, {have.max():.6g}] km but the model's grid needs "
                f"[{need[0]:.6g}, {need[-1]:.6g}] km; give a forecast over the model's domain"
            )
    times = np.asarray(ds["time"].values, float)
    if not _covers(times, t0, t_end):
        _fail(
            f"covers times [{times.min():g}, {times.max():g}] s but the episode needs [{t0:g}, {t_end:g}] s "
            "(reset's t0 and t_end); give a forecast over the episode"
        )
    same = all(
        ds.sizes[d] == grid.coord(d).size and np.allclose(ds[d].values, grid.coord(d), rtol=0, atol=1e-6)
        for d in ("x", "y", "z")
    )
    if same:
        ds = ds.assign_coords(x=grid.x, y=grid.y, z=grid.z)
    else:  # linear; the grid's points within COVER_TOL past the forecast's edge take the edge's value
        at = {d: np.clip(grid.coord(d), float(ds[d].min()), float(ds[d].max())) for d in ("x", "y", "z")}
        ds = ds.interp(at).assign_coords(x=grid.x, y=grid.y, z=grid.z)
    for name in ds.data_vars:
        if not np.all(np.isfinite(ds[name].values)):
            _fail(f"{name} has NaN or infinite values on the model's grid; fill them or crop the forecast")
    for name in ds.data_vars:
        ds[name].attrs["units"] = "m s-1"
    return ds.assign_coords(time=("time", times, {"units": "s"}))
