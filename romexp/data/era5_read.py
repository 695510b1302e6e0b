"""Reading ERA5-like pressure-level files: one normalized, checked dataset per file, then joined.

Layouts (NetCDF, or GRIB through cfgrib):
- CDS current: dims ``valid_time``, ``pressure_level`` (hPa), ``latitude``, ``longitude``;
- CDS legacy: dims ``time``, ``level`` (millibars), packed int16 values, maybe an ``expver`` dim;
- other NWP files: level dims ``isobaricInhPa``, ``plev`` or ``pressure``; a scalar
  ``valid_time`` (or ``time``) for one analysis time; cfgrib forecasts with a ``step`` dim and
  ``valid_time`` along it.
Variables (aliases in ``VAR_ALIASES``): ``u``, ``v`` (m/s, required), ``w`` (omega, Pa/s),
``t`` (K), ``z`` (geopotential m2 s-2, or geopotential height ``gh`` in m / gpm, converted to
geopotential by z = g gh). Only the variables asked for are checked and loaded.
Issue time of a file (forecasts): a scalar ``forecast_reference_time`` coordinate, the scalar
GRIB reference ``time`` beside a ``valid_time`` axis, or a global attribute ``issue_time`` /
``forecast_reference_time``; recorded in ``attrs['issue_time']`` (None when the file has none).
"""

from __future__ import annotations

import glob
import logging
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

import numpy as np
import xarray as xr

from romexp.data.era5_geometry import G0
from romexp.errors import ERA5Error

log = logging.getLogger("romexp.data.era5")

GRIB_SUFFIXES = (".grib", ".grb", ".grib2", ".grb2")
MIN_POINTS = 3
"""Grid points needed per axis: the Galerkin model takes second-order derivatives on each axis."""
AXES = ("time", "level", "latitude", "longitude")
ALL_VARS = ("u", "v", "w", "t", "z")

DIM_ALIASES = {
    "time": ("valid_time", "time"),
    "level": ("pressure_level", "level", "isobaricInhPa", "plev", "pressure"),
    "latitude": ("latitude", "lat"),
    "longitude": ("longitude", "lon"),
}
VAR_ALIASES = {
    "u": ("u", "u_component_of_wind"),
    "v": ("v", "v_component_of_wind"),
    "w": ("w", "vertical_velocity"),
    "t": ("t", "temperature"),
    "z": ("z", "geopotential", "gh", "geopotential_height"),
}
_MPS = {"m s**-1": 1.0, "m s-1": 1.0, "m/s": 1.0, "m s^-1": 1.0, "m.s-1": 1.0}
# factor to the SI unit the reader works in (m/s, Pa/s, K, geopotential m2 s-2)
UNITS = {
    "u": _MPS,
    "v": _MPS,
    "w": {"Pa s**-1": 1.0, "Pa s-1": 1.0, "Pa/s": 1.0, "Pa s^-1": 1.0, "Pa.s-1": 1.0},
    "t": {"K": 1.0, "kelvin": 1.0, "Kelvin": 1.0},
    # geopotential in m2 s-2, or a geopotential height in m (GRIB 'gh', units 'gpm'): times g
    "z": {"m**2 s**-2": 1.0, "m2 s-2": 1.0, "m^2 s^-2": 1.0, "m**2/s**2": 1.0, "m2/s2": 1.0, "m": G0, "gpm": G0},
}
_HEIGHT_NAMES = ("gh", "geopotential_height")  # without units: a geopotential height in m
PRESSURE_UNITS = {
    "hPa": 100.0,
    "hpa": 100.0,
    "millibars": 100.0,
    "millibar": 100.0,
    "mbar": 100.0,
    "mb": 100.0,
    "hectopascal": 100.0,
    "hectopascals": 100.0,
    "Pa": 1.0,
    "pa": 1.0,
    "pascal": 1.0,
    "pascals": 1.0,
}
_DEGREE_UNITS = {
    "latitude": {"degrees_north", "degree_north", "degrees_N", "degreeN", "degrees", "degree"},
    "longitude": {"degrees_east", "degree_east", "degrees_E", "degreeE", "degrees", "degree"},
}


def fail(where: str, var: str | None, what: str) -> NoReturn:
    raise ERA5Error(f"{where}: {f'variable {var!r}: ' if var else ''}{what}")


def when(t) -> str:
    """A datetime64 as 'YYYY-MM-DD HH:MM'."""
    return np.datetime_as_string(np.datetime64(t, "m"), unit="m").replace("T", " ")


def expand_paths(paths, key: str = "data.paths") -> list[Path]:
    """Files of ``paths``: a path, a glob, a folder (its .nc/.grib files) or a list of those."""
    if paths is None or (isinstance(paths, str) and not paths.strip()):
        raise ERA5Error(f"{key}: not set; give the ERA5 files, e.g. {key}='era5/*.nc' (download them with romexp-era5)")
    items = [paths] if isinstance(paths, (str, os.PathLike)) else list(paths)
    out: list[Path] = []
    for item in items:
        s = os.path.expanduser(str(item))
        if any(ch in s for ch in "*?["):
            hits = sorted(glob.glob(s))
            if not hits:
                raise ERA5Error(f"{key}: {item!r} matches no file")
            out.extend(Path(h) for h in hits if Path(h).is_file())
        elif Path(s).is_dir():
            files = sorted(p for p in Path(s).iterdir() if p.suffix in (".nc", ".nc4", *GRIB_SUFFIXES))
            if not files:
                raise ERA5Error(f"{key}: folder {item!r} holds no .nc or .grib file")
            out.extend(files)
        elif Path(s).is_file():
            out.append(Path(s))
        else:
            raise ERA5Error(f"{key}: {item!r} does not exist")
    seen, uniq = set(), []
    for p in out:
        if p.resolve() not in seen:
            seen.add(p.resolve())
            uniq.append(p)
    return uniq


def _open(path: Path) -> xr.Dataset:
    with open(path, "rb") as fh:
        magic = fh.read(4)
    if magic[:2] == b"PK":
        fail(
            str(path),
            None,
            "is a zip archive (the CDS zips multi-file requests); unzip it and give the .nc files inside",
        )
    engine = None
    if path.suffix.lower() in GRIB_SUFFIXES or magic == b"GRIB":
        try:
            import cfgrib  # noqa: F401
        except ImportError:
            fail(
                str(path),
                None,
                "is a GRIB file and cfgrib is not installed; pip install 'romexp[era5]' "
                "(cfgrib, eccodes), or download NetCDF (romexp-era5 does)",
            )
        engine = "cfgrib"
    try:
        kw: dict[str, Any] = {"backend_kwargs": {"indexpath": ""}} if engine == "cfgrib" else {}  # no .idx files
        return xr.open_dataset(path, engine=engine, mask_and_scale=True, decode_times=True, **kw)
    except Exception as exc:
        fail(str(path), None, f"cannot be read as {'GRIB' if engine else 'NetCDF'}: {type(exc).__name__}: {exc}")
    raise AssertionError  # unreachable


def _merge_expver(ds: xr.Dataset) -> xr.Dataset:
    """Legacy files mixing ERA5 and ERA5T carry an ``expver`` dim: take the first value present."""
    parts = [ds.isel(expver=i, drop=True) for i in range(ds.sizes["expver"])]
    out = parts[0]
    for p in parts[1:]:
        out = out.combine_first(p)
    return out


def _scalar_time(ds: xr.Dataset, name: str):
    if name in ds.coords and ds[name].ndim == 0 and np.asarray(ds[name].values).dtype.kind == "M":
        return np.asarray(ds[name].values).astype("datetime64[s]")
    return None


def _issue_time(ds: xr.Dataset, where: str):
    """The forecast's issue (reference) time recorded in the file, or None."""
    t = _scalar_time(ds, "forecast_reference_time")
    if t is None and ("valid_time" in ds.dims or "valid_time" in ds.coords):
        t = _scalar_time(ds, "time")  # GRIB: time = reference, valid_time = time + step
    for key in ("issue_time", "forecast_reference_time"):
        if t is None and key in ds.attrs:
            try:
                t = np.datetime64(str(ds.attrs[key]).replace("Z", ""), "s")
            except ValueError:
                fail(where, None, f"global attribute {key}={ds.attrs[key]!r} is not an ISO time")
    return t


def _time_axis(ds: xr.Dataset) -> xr.Dataset:
    """Make the valid time a dimension: cfgrib's ``step`` axis, or a scalar time (one analysis)."""
    if any(n in ds.dims for n in DIM_ALIASES["time"]):
        return ds
    if "step" in ds.dims and "valid_time" in ds.coords and ds["valid_time"].dims == ("step",):
        return ds.swap_dims(step="valid_time").drop_vars([c for c in ("step", "time") if c in ds.coords])
    for name in DIM_ALIASES["time"]:
        if _scalar_time(ds, name) is not None:
            others = [c for c in ("valid_time", "time", "step") if c != name and c in ds.coords and ds[c].ndim == 0]
            return ds.drop_vars(others).expand_dims(name)
    return ds


def _find_dim(ds: xr.Dataset, where: str, canon: str) -> str:
    for name in DIM_ALIASES[canon]:
        if name in ds.dims:
            return name
    fail(
        where,
        None,
        f"no {canon} dimension (looked for {', '.join(DIM_ALIASES[canon])}; the "
        f"file has dims {dict(ds.sizes)}); expected an ERA5 pressure-level file",
    )
    raise AssertionError


def _check_monotonic(values: np.ndarray, where: str, name: str) -> None:
    d = np.diff(values.astype("float64") if values.dtype.kind != "M" else values.astype("int64"))
    if d.size and not (np.all(d > 0) or np.all(d < 0)):
        i = int(np.flatnonzero(d <= 0)[0] if d[0] > 0 else np.flatnonzero(d >= 0)[0])
        kind = "repeats a value" if d[i] == 0 else "is not monotonic"
        fail(
            where,
            name,
            f"coordinate {kind} (index {i}: {values[i]} then {values[i + 1]}); "
            "coordinates must be strictly increasing or decreasing",
        )


@dataclass
class Selection:
    area: tuple[float, ...] | None  # (N, W, S, E) degrees
    levels_hpa: tuple[float, ...] | None
    hours: tuple[int, ...] | None
    dates: frozenset | None
    variables: tuple[str, ...] = ALL_VARS  # what to check and load (u, v always)


def _variables(ds: xr.Dataset, where: str, want: tuple[str, ...]) -> tuple[xr.Dataset, dict]:
    """Keep the wanted variables under their canonical names; their unit factors to SI."""
    found = {}
    for canon, aliases in VAR_ALIASES.items():
        if canon in want:
            present = [a for a in aliases if a in ds.data_vars]
            if present:
                found[canon] = present[-1]  # (unchanged rule: the last alias the file has)
    for req in ("u", "v"):
        if req not in found:
            fail(
                where,
                req,
                f"missing (the file has {sorted(map(str, ds.data_vars))}); the eastward "
                "and northward winds u and v are required",
            )
    ds = ds[[found[c] for c in found]].rename({found[c]: c for c in found if found[c] != c})
    ds = ds.reset_coords(drop=True)
    factors = {}
    for c in found:
        if set(ds[c].dims) != set(AXES):
            fail(where, c, f"has dims {ds[c].dims}; expected (time, level, latitude, longitude)")
        units = ds[c].attrs.get("units")
        if units is None:
            factors[c] = G0 if found[c] in _HEIGHT_NAMES else 1.0
        elif units not in UNITS[c]:
            fail(where, c, f"has units {units!r}; expected {sorted(UNITS[c])[0]!r} (one of {sorted(UNITS[c])})")
        else:
            factors[c] = UNITS[c][units]
    return ds, factors


def read_file(path: Path, sel: Selection) -> xr.Dataset | None:
    """One file, normalized: dims (time, level [Pa, decreasing], latitude [increasing],
    longitude [increasing]); the selected variables present, lazily indexed. Coordinates and
    units are checked here; values are loaded by ``load_checked``. None: no selected time."""
    where = str(path)
    ds = _open(path)
    if "expver" in ds.dims:
        ds = _merge_expver(ds)
    issue = _issue_time(ds, where)
    ds = _time_axis(ds)
    names = {c: _find_dim(ds, where, c) for c in DIM_ALIASES}
    # a coordinate named like a canonical axis that is not that axis (e.g. GRIB's reference 'time')
    ds = ds.drop_vars([v for v in ds.variables if v in DIM_ALIASES and v not in names.values()])
    ds = ds.rename({v: k for k, v in names.items() if v != k})
    for extra in [d for d in ds.dims if d not in DIM_ALIASES]:
        if ds.sizes[extra] != 1:
            fail(
                where,
                None,
                f"has an extra dimension {extra!r} of size {ds.sizes[extra]} (an ensemble?); select one member first",
            )
        ds = ds.isel({extra: 0}, drop=True)
    ds, factors = _variables(ds, where, tuple(sel.variables))

    t = np.asarray(ds["time"].values)
    if t.dtype.kind != "M":
        fail(
            where,
            names["time"],
            f"time coordinate was not decoded to dates (dtype {t.dtype}, "
            f"units {ds['time'].attrs.get('units')!r}); expected CF time units",
        )
    for canon in AXES:
        _check_monotonic(np.asarray(ds[canon].values), where, names[canon])
    for canon in ("latitude", "longitude"):
        units = ds[canon].attrs.get("units")
        if units is not None and units not in _DEGREE_UNITS[canon]:
            fail(
                where,
                names[canon],
                f"coordinate has units {units!r}; expected degrees ({sorted(_DEGREE_UNITS[canon])[0]})",
            )
    lat = np.asarray(ds["latitude"].values, float)
    if np.any(np.abs(lat) > 90):
        fail(where, names["latitude"], f"coordinate has values outside [-90, 90]: {lat.min()}..{lat.max()}")
    punits = ds["level"].attrs.get("units")
    if punits is None:
        fail(
            where,
            names["level"],
            "pressure coordinate has no units attribute; expected 'hPa' (or 'Pa'); set ds[...].attrs['units']",
        )
    if punits not in PRESSURE_UNITS:
        fail(where, names["level"], f"pressure coordinate has units {punits!r}; expected hPa (millibars) or Pa")
    p_pa = np.asarray(ds["level"].values, float) * PRESSURE_UNITS[punits]
    if np.any(p_pa <= 0) or np.any(p_pa > 1.2e5):
        fail(
            where,
            names["level"],
            f"pressure values {np.round(p_pa / 100, 3).tolist()} hPa are not "
            f"atmospheric pressures (units {punits!r} wrong?)",
        )
    ds = ds.assign_coords(level=("level", p_pa))

    # longitudes around the area's centre (or in [-180, 180))
    lon = np.asarray(ds["longitude"].values, float)
    ref: float | None
    if sel.area is not None:
        n, w, s, e = sel.area
        ref = (w + (e + 360.0 if e < w else e)) / 2
    else:
        ref = 0.0 if lon.max() > 180 else None
    if ref is not None:
        lon = (lon - ref + 180.0) % 360.0 - 180.0 + ref
    ds = ds.assign_coords(longitude=("longitude", lon), latitude=("latitude", lat))  # float64
    ds = ds.sortby(["latitude", "longitude"]).sortby("level", ascending=False).sortby("time")
    if np.any(np.diff(ds["longitude"].values) <= 0):
        fail(where, names["longitude"], "coordinate repeats a longitude after wrapping to 360 degrees")

    if sel.area is not None:
        n, w, s, e = sel.area
        if e < w:
            e += 360.0
        la, lo = ds["latitude"].values, ds["longitude"].values
        ds = ds.isel(
            latitude=np.flatnonzero((la >= s - 1e-6) & (la <= n + 1e-6)),
            longitude=np.flatnonzero((lo >= w - 1e-6) & (lo <= e + 1e-6)),
        )
        for canon in ("latitude", "longitude"):
            if ds.sizes[canon] < MIN_POINTS:
                vals = la if canon == "latitude" else lo
                fail(
                    where,
                    names[canon],
                    f"the area [N, W, S, E] = {list(sel.area)} keeps "
                    f"{ds.sizes[canon]} {canon} point(s) of the file ({vals.min():g} to "
                    f"{vals.max():g}); at least {MIN_POINTS} are needed (the Galerkin model "
                    "takes second-order derivatives): widen data.area",
                )
    if sel.levels_hpa is not None:
        have = np.asarray(ds["level"].values) / 100.0
        idx = []
        for lev in sel.levels_hpa:
            hit = np.flatnonzero(np.isclose(have, lev, rtol=0, atol=1e-6))
            if not hit.size:
                fail(
                    where,
                    names["level"],
                    f"pressure level {lev:g} hPa requested by data.levels_hpa is "
                    f"not in the file (it has {np.round(have, 3).tolist()} hPa)",
                )
            idx.append(int(hit[0]))
        ds = ds.isel(level=sorted(set(idx)))
    for canon, what, key in (
        ("level", "pressure level", "data.levels_hpa (or give files with more levels)"),
        ("latitude", "latitude", "data.area (or give a larger box)"),
        ("longitude", "longitude", "data.area (or give a larger box)"),
    ):
        if ds.sizes[canon] < MIN_POINTS:
            fail(
                where,
                names[canon],
                f"{ds.sizes[canon]} {what}(s) selected; at least {MIN_POINTS} are needed "
                f"(the Galerkin model takes second-order derivatives on each axis): "
                f"change {key}",
            )
    tt = ds["time"].values
    keep = np.ones(tt.size, bool)
    if sel.hours is not None:
        keep &= np.isin(tt.astype("datetime64[h]").astype("int64") % 24, np.asarray(sel.hours))
    if sel.dates is not None:
        keep &= np.isin(tt.astype("datetime64[D]"), np.array(sorted(sel.dates), dtype="datetime64[D]"))
    if not keep.any():
        ds.close()
        return None
    ds = ds.isel(time=np.flatnonzero(keep))
    return ds.transpose(*AXES).assign_attrs(
        file=where, time_name=names["time"], level_name=names["level"], factors=factors, issue_time=issue
    )


def load_checked(ds: xr.Dataset) -> xr.Dataset:
    """Load the values as float64 in SI (z as geopotential) and reject NaN / infinite values."""
    where = ds.attrs["file"]
    out = {}
    for name in ds.data_vars:
        var = str(name)
        a = np.asarray(ds[var].values, dtype=float) * ds.attrs["factors"][var]
        bad = ~np.isfinite(a)
        if bad.any():
            i = np.unravel_index(int(np.flatnonzero(bad)[0]), a.shape)
            first = (
                f"first at time {np.datetime_as_string(ds['time'].values[i[0]], unit='m')}, "
                f"{ds['level'].values[i[1]] / 100:g} hPa, lat {ds['latitude'].values[i[2]]:g}, "
                f"lon {ds['longitude'].values[i[3]]:g}"
            )
            hint = " or set data.vertical_wind=false" if var in ("w", "t") else ""
            fail(
                where,
                var,
                f"has {int(bad.sum())} NaN or missing value(s) in the selected domain "
                f"({first}); crop the area, levels or times, or fill them{hint}",
            )
        out[var] = (AXES, a)
    keep = ("file", "time_name", "level_name", "issue_time")
    res = xr.Dataset(out, coords={c: ds[c].values for c in AXES}, attrs={k: ds.attrs[k] for k in keep})
    ds.close()
    return res


def same_axes(
    a: xr.Dataset,
    b: xr.Dataset,
    what: str = "all files must share one grid (use data.area / data.levels_hpa to cut them alike)",
) -> None:
    """Refuse ``b`` unless its level, latitude and longitude coordinates are those of ``a``."""
    for c in ("level", "latitude", "longitude"):
        ca, cb = a[c].values, b[c].values
        if ca.shape != cb.shape or not np.allclose(ca, cb, rtol=0, atol=1e-6 * max(1.0, np.abs(ca).max())):
            show = (lambda v: np.round(v / 100, 3).tolist()) if c == "level" else (lambda v: np.round(v, 4).tolist())
            fail(
                f"{b.attrs['file']}",
                c,
                f"coordinate differs from {a.attrs['file']} ({show(cb)} vs "
                f"{show(ca)}{' hPa' if c == 'level' else ''}); {what}",
            )


def combine(parts: list[xr.Dataset]) -> xr.Dataset:
    """Join loaded files along time (variables common to all); ``file_id`` numbers the files."""
    ref = parts[0]
    common = {str(v) for v in ref.data_vars}
    for p in parts[1:]:
        same_axes(ref, p)
        common &= {str(v) for v in p.data_vars}
    for p in parts:
        dropped = sorted({str(v) for v in p.data_vars} - common)
        if dropped:
            log.warning("ERA5: %s dropped from %s: not in every file", ", ".join(dropped), p.attrs["file"])
    keep: list[str] = sorted(common, key="uvwtz".index)
    parts = [
        p[keep].assign_coords(
            file_id=("time", np.full(p.sizes["time"], i)),
            level=ref["level"].values,
            latitude=ref["latitude"].values,
            longitude=ref["longitude"].values,
        )
        for i, p in enumerate(parts)
    ]
    ds = xr.concat(parts, dim="time", combine_attrs="drop")
    ds = ds.isel(time=np.argsort(ds["time"].values, kind="stable"))
    t, files = ds["time"].values, ds["file_id"].values
    dup = np.flatnonzero(np.diff(t) == np.timedelta64(0))
    if dup.size:
        i = int(dup[0])
        a, b = parts[files[i]].attrs["file"], parts[files[i + 1]].attrs["file"]
        where = a if a == b else f"{a} and {b}"
        fail(where, "time", f"{np.datetime_as_string(t[i], unit='m')} appears twice; give each time once")
    ds.attrs["files"] = [p.attrs["file"] for p in parts]
    ds.attrs["issue_times"] = [p.attrs.get("issue_time") for p in parts]
    ds.attrs["time_name"], ds.attrs["level_name"] = ref.attrs["time_name"], ref.attrs["level_name"]
    return ds


def read_all(paths, sel: Selection, key: str = "data.paths") -> xr.Dataset:
    """All files of ``paths`` checked, cut and joined: dims (time, level, latitude, longitude)."""
    files = expand_paths(paths, key)
    lazy = [p for p in (read_file(f, sel) for f in files) if p is not None]
    names = ", ".join(map(str, files[:3])) + (f" and {len(files) - 3} more" if len(files) > 3 else "")
    if not lazy:
        fail(names, "time", "no time step left after selecting data.hours / dates")
    for p in lazy[1:]:
        same_axes(lazy[0], p)
    return combine([load_checked(p) for p in lazy])
