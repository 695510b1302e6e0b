"""Small ERA5-format NetCDF files for the tests, in the two layouts the Climate Data Store delivers.

current (CDS since 2024): dims valid_time (int64 seconds since 1970), pressure_level (hPa,
    stored decreasing), latitude (descending), longitude; scalar coordinate ``number`` and
    string coordinate ``expver`` along valid_time; float32 values (or packed).
legacy: dims time (int32 hours since 1900-01-01), level (int32 millibars, increasing),
    latitude (descending), longitude; int16 values packed with scale_factor / add_offset,
    _FillValue and missing_value -32767.
Variable attributes copy those of real files (units 'm s**-1', long_name, standard_name).

The fields are smooth and realistic for the stratosphere over 49 N: a wind that weakens and
turns with height (westerlies at 15 km, southerlies, easterlies, then northerlies aloft, so that
a balloon can find most directions), two non-divergent
plane waves carried by the mean wind of their level (frozen turbulence), whose phases change
from day to day, and a diurnal oscillation; temperature and geopotential follow the standard
atmosphere with a known offset ``Z_OFFSET_M`` (so geopotential altitude = ISA + 120 m), omega
of a few hundredths of Pa/s.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from romexp.data.era5 import G0, R_EARTH, standard_atmosphere_altitude

Z_OFFSET_M = 120.0  # geopotential height of each level = ISA altitude + this
LAT = (50.0, 49.5, 49.0, 48.5, 48.0)  # descending, as ERA5 stores it
LON = (-82.0, -81.5, -81.0, -80.5, -80.0)
LEVELS = (10, 30, 70, 125)  # hPa
DATES = ("2023-01-10", "2023-01-17", "2023-02-03")
HOURS = tuple(range(6))

ATTRS = {
    "u": {"units": "m s**-1", "long_name": "U component of wind", "standard_name": "eastward_wind"},
    "v": {"units": "m s**-1", "long_name": "V component of wind", "standard_name": "northward_wind"},
    "w": {
        "units": "Pa s**-1",
        "long_name": "Vertical velocity",
        "standard_name": "lagrangian_tendency_of_air_pressure",
    },
    "t": {"units": "K", "long_name": "Temperature", "standard_name": "air_temperature"},
    "z": {"units": "m**2 s**-2", "long_name": "Geopotential", "standard_name": "geopotential"},
}


def isa_temperature(h: np.ndarray) -> np.ndarray:
    h = np.asarray(h, float)
    return np.where(h < 11e3, 288.15 - 6.5e-3 * h, np.where(h < 20e3, 216.65, 216.65 + 1e-3 * (h - 20e3)))


def fields(dates=DATES, hours=HOURS, levels=LEVELS, lat=LAT, lon=LON, seed: int = 0) -> dict:
    """Raw ERA5-unit arrays (time, level, lat, lon) in the order of the arguments, and the times."""
    times = np.array([np.datetime64(f"{d}T{h:02d}:00") for d in dates for h in hours], dtype="datetime64[ns]")
    p = np.asarray(levels, float) * 100.0
    H = standard_atmosphere_altitude(p) + Z_OFFSET_M
    s = (H - 15e3) / 16e3  # 0 at 15 km, 1 at 31 km
    la, lo = np.deg2rad(np.asarray(lat, float)), np.deg2rad(np.asarray(lon, float))
    hours_abs = (times - times[0]).astype("timedelta64[s]").astype(float) / 3600.0
    day = (times.astype("datetime64[D]") - times[0].astype("datetime64[D]")).astype(int)
    rng = np.random.default_rng(seed)
    phase = rng.uniform(0, 2 * np.pi, size=(day.max() + 1, 3))[day]  # per day
    T_, S_, Y_, X_ = np.meshgrid(hours_abs, s, la - la.mean(), lo - lo.mean(), indexing="ij")
    ph = [phase[:, i][:, None, None, None] for i in range(3)]
    speed = 20.0 - 12.0 * S_
    turn = 1.6 * np.pi * S_  # direction turns ~290 deg over the column
    ubar, vbar = speed * np.cos(turn), speed * np.sin(turn)
    # two non-divergent plane waves (streamfunctions) carried by the mean wind of their level
    # (Taylor's frozen turbulence: d/dt + ubar . grad = 0), plus a uniform diurnal oscillation
    cos0 = np.cos(np.deg2rad(np.mean(lat)))
    xa = R_EARTH * cos0 * X_ - ubar * T_ * 3600.0  # m, in the frame moving with the mean wind
    ya = R_EARTH * Y_ - vbar * T_ * 3600.0
    kappa = 2 * np.pi / 300e3  # 300 km waves
    waves_u = np.zeros_like(xa)
    waves_v = np.zeros_like(xa)
    for kx, ky, amp, p_ in ((kappa, 0.5 * kappa, 4.0, ph[0]), (0.3 * kappa, 0.7 * kappa, 2.5 * (1 + S_), ph[1])):
        c = amp * np.cos(kx * xa + ky * ya + p_) / np.hypot(kx, ky)
        waves_u += -ky * c  # u = -d psi / dy
        waves_v += kx * c  # v = +d psi / dx: non-divergent
    k = 2 * np.pi / np.deg2rad(3.0)  # for t, z, omega (radians of lat/lon)
    tide = 1.5 * np.sin(2 * np.pi * T_ / 24.0 + ph[2] + 2 * np.pi * S_)
    u = ubar + waves_u + tide
    v = vbar + waves_v - 0.5 * tide
    t = isa_temperature(H)[None, :, None, None] + 3.0 * np.sin(k * X_ + ph[1]) * np.cos(k * Y_)
    # zero-mean geopotential perturbation over (time, lat, lon): the altitude comes out exact
    dz = 40.0 * np.sin(k * X_ + ph[2]) * np.cos(k * Y_) * (1 + S_)
    z = G0 * (H[None, :, None, None] + dz - dz.mean(axis=(0, 2, 3), keepdims=True))
    P_ = np.asarray(levels, float)[None, :, None, None] / 125.0
    w = 0.03 * P_ * np.sin(k * X_ - k * Y_ + ph[0]) * np.cos(np.pi * S_)  # omega ~ p
    return {"times": times, "u": u, "v": v, "w": w, "t": t, "z": z, "altitude": H}


def _pack(a: np.ndarray) -> dict:
    lo, hi = float(np.min(a)), float(np.max(a))
    scale = (hi - lo) / (2**16 - 4) if hi > lo else 1.0
    return {"dtype": "int16", "scale_factor": scale, "add_offset": (hi + lo) / 2, "_FillValue": np.int16(-32767)}


def write_era5(
    path,
    layout: str = "current",
    dates=DATES,
    hours=HOURS,
    levels=LEVELS,
    lat=LAT,
    lon=LON,
    variables=("u", "v", "w", "t", "z"),
    pack: bool = True,
    seed: int = 0,
    mutate=None,
) -> Path:
    """Write one ERA5-format file; ``mutate(ds) -> ds`` edits the decoded dataset before writing."""
    path = Path(path)
    f = fields(dates, hours, levels, lat, lon, seed)
    if layout == "current":
        tdim, ldim = "valid_time", "pressure_level"
        order = np.argsort(levels)[::-1]  # pressure stored decreasing
        coords = {
            "valid_time": (tdim, f["times"], {"long_name": "time", "standard_name": "time"}),
            "pressure_level": (
                ldim,
                np.asarray(levels, float)[order],
                {
                    "units": "hPa",
                    "long_name": "pressure",
                    "standard_name": "air_pressure",
                    "positive": "down",
                    "stored_direction": "decreasing",
                },
            ),
            "latitude": (
                "latitude",
                np.asarray(lat, float),
                {
                    "units": "degrees_north",
                    "standard_name": "latitude",
                    "long_name": "latitude",
                    "stored_direction": "decreasing",
                },
            ),
            "longitude": (
                "longitude",
                np.asarray(lon, float),
                {"units": "degrees_east", "standard_name": "longitude", "long_name": "longitude"},
            ),
            "number": (
                (),
                np.int64(0),
                {"long_name": "ensemble member numerical id", "units": "1", "standard_name": "realization"},
            ),
            "expver": (tdim, np.array(["0001"] * f["times"].size, dtype=object), {"long_name": "Experiment version"}),
        }
        gattrs = {
            "GRIB_centre": "ecmf",
            "GRIB_centreDescription": "European Centre for Medium-Range Weather Forecasts",
            "Conventions": "CF-1.7",
            "institution": "European Centre for Medium-Range Weather Forecasts",
            "history": "earthkit.data conversion (test fixture)",
        }
        tenc = {"units": "seconds since 1970-01-01", "calendar": "proleptic_gregorian", "dtype": "int64"}
    elif layout == "legacy":
        tdim, ldim = "time", "level"
        order = np.argsort(levels)  # millibars increasing
        coords = {
            "time": (tdim, f["times"], {"long_name": "time"}),
            "level": (ldim, np.asarray(levels, "int32")[order], {"units": "millibars", "long_name": "pressure_level"}),
            "latitude": ("latitude", np.asarray(lat, "float32"), {"units": "degrees_north", "long_name": "latitude"}),
            "longitude": ("longitude", np.asarray(lon, "float32"), {"units": "degrees_east", "long_name": "longitude"}),
        }
        gattrs = {"Conventions": "CF-1.6", "history": "2023-03-01 10:00:00 GMT by grib_to_netcdf-2.25.1 (test fixture)"}
        tenc = {"units": "hours since 1900-01-01 00:00:00.0", "calendar": "gregorian", "dtype": "int32"}
    else:
        raise ValueError(layout)
    dims = (tdim, ldim, "latitude", "longitude")
    data = {v: (dims, f[v][:, order], dict(ATTRS[v])) for v in variables}
    ds = xr.Dataset(data, coords=coords, attrs=gattrs)
    if mutate is not None:
        ds = mutate(ds)
    enc = {tdim: tenc} if tdim in ds.coords else {}
    for v in ds.data_vars:
        if pack and np.issubdtype(ds[v].dtype, np.floating) and np.all(np.isfinite(ds[v].values)):
            enc[v] = _pack(ds[v].values)
            if layout == "legacy":
                enc[v]["missing_value"] = np.int16(-32767)
        elif np.issubdtype(ds[v].dtype, np.floating):
            enc[v] = {"dtype": "float32", "_FillValue": np.float32(np.nan)}
    ds.to_netcdf(path, encoding=enc)
    return path


def write_days(folder, dates, layout: str = "current", **kw) -> list[Path]:
    """One file per date, as one CDS request per day gives."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    return [write_era5(folder / f"era5_{d}.nc", layout, dates=(d,), seed=i, **kw) for i, d in enumerate(dates)]


def write_grib(
    path,
    dates=DATES[:1],
    hours=HOURS,
    levels=LEVELS,
    lat=LAT,
    lon=LON,
    variables=("u", "v", "w", "t", "gh"),
    seed: int = 0,
    issue=None,
    offset_mps: float = 0.0,
) -> Path:
    """Write a GRIB2 file of the same fields with eccodes (from its ``regular_ll_pl_grib2`` sample).

    ``gh`` is the geopotential height z / g in gpm (as GFS/IFS GRIB carry it). ``issue``
    ('YYYY-MM-DDTHH'): write a forecast issued then, each time as a lead ``step`` (hours);
    otherwise each time is an analysis. ``offset_mps`` is added to u and v (a forecast error).
    """
    import eccodes

    path = Path(path)
    f = fields(dates, hours, levels, lat, lon, seed)
    f["gh"] = f["z"] / G0
    f["u"], f["v"] = f["u"] + offset_mps, f["v"] + offset_mps
    lat, lon = np.asarray(lat, float), np.asarray(lon, float) % 360.0
    issue_t = None if issue is None else np.datetime64(issue, "h")
    with open(path, "wb") as fh:
        for it, t in enumerate(f["times"]):
            ref = np.datetime64(t, "h") if issue_t is None else issue_t
            step = int((np.datetime64(t, "h") - ref).astype(int))
            day = str(ref.astype("datetime64[D]")).replace("-", "")
            hour = int((ref - ref.astype("datetime64[D]")).astype(int))
            for il, lev in enumerate(levels):
                for var in variables:
                    h = eccodes.codes_grib_new_from_samples("regular_ll_pl_grib2")
                    eccodes.codes_set_key_vals(
                        h,
                        {
                            "Ni": lon.size,
                            "Nj": lat.size,
                            "latitudeOfFirstGridPointInDegrees": float(lat[0]),
                            "latitudeOfLastGridPointInDegrees": float(lat[-1]),
                            "longitudeOfFirstGridPointInDegrees": float(lon[0]),
                            "longitudeOfLastGridPointInDegrees": float(lon[-1]),
                            "iDirectionIncrementInDegrees": float(abs(lon[1] - lon[0])),
                            "jDirectionIncrementInDegrees": float(abs(lat[1] - lat[0])),
                            "dataDate": int(day),
                            "dataTime": hour * 100,
                            "level": int(lev),
                            "shortName": var,
                        },
                    )
                    if step:
                        eccodes.codes_set(h, "step", step)
                    eccodes.codes_set(h, "bitsPerValue", 24)
                    eccodes.codes_set_values(h, np.ascontiguousarray(f[var][it, il], float).reshape(-1))
                    eccodes.codes_write(h, fh)
                    eccodes.codes_release(h)
    return path
