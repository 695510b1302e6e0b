"""ERA5 pressure-level winds from the user's files, as contract datasets (``romexp.data.contract``).

Input
    NetCDF files as the Copernicus Climate Data Store delivers them (``romexp-era5`` fetches
    them), in either layout:
    - current (CDS since 2024): dims ``valid_time``, ``pressure_level`` (hPa), ``latitude``,
      ``longitude``; extra coordinates ``number``, ``expver`` (dropped);
    - legacy: dims ``time``, ``level`` (millibars), ``latitude``, ``longitude``; values often
      packed as int16 with ``scale_factor``/``add_offset`` (decoded by xarray); an ``expver``
      dimension (ERA5/ERA5T mix) is merged.
    GRIB files (``.grib``, ``.grb``, ``.grib2``) are read through cfgrib when it is installed.
    Every file holds all variables of its times (one CDS request); files are joined along time.
    Variables: ``u``, ``v`` (m/s, required); ``w`` (pressure velocity omega, Pa/s), ``t`` (K),
    ``z`` (geopotential, m2 s-2), optional.

Output (the contract: dims (time, z, y, x), coordinates in m and s)
    Projection: local equirectangular about the domain centre (lat0, lon0), the midpoint of the
    selected latitude and longitude ranges, with R = 6371 km:
        x = R cos(lat0) (lon - lon0) pi/180,     y = R (lat - lat0) pi/180.
    It keeps the grid rectilinear; the east-west metric is exact at lat0 and off by
    cos(lat)/cos(lat0) - 1 elsewhere (about +-2 % at +-1 degree around 49 N). ``lat`` (on y)
    and ``lon`` (on x) stay as auxiliary coordinates.
    Altitude of each pressure level: the mean over the domain and all times of z / g
    (g = 9.80665 m s-2, so a geopotential height) when ``z`` is present, else the ICAO
    standard atmosphere (also a geopotential altitude). The level pressure (Pa) is kept as the
    auxiliary coordinate ``pressure`` on z; z increases, so pressure decreases.
    Vertical wind: w = -omega R_d T / (p g) (hydrostatic, R_d = 287.05 J kg-1 K-1) when
    ``t`` is present; without ``t`` the vertical wind is dropped (logged).
    Quadrature: ``cell_volume`` = R^2 cos(lat) dlambda dphi dz with trapezoid widths (radians,
    m): the true volumes of the spherical cells (shell radius R), non-uniform in z.
    Time: seconds since ``attrs['t0']``, the first time of each span (ISO string). The
    ``segment`` coordinate numbers the contiguous pieces: a gap larger than 1.5 sampling
    steps starts a new one (days that are not contiguous), so snapshot POD uses all of them
    and anything that needs time derivatives stays inside a segment.
    Attributes: ``source='era5'``, ``lat0``, ``lon0``, ``projection``, ``altitude_source``,
    ``dates``, ``files``, ``viscosity_x/y/z`` (the eddy viscosity below); no ``periodic``
    attribute (the box is open on every side) and no ``inner_product_weights`` (all ones).

Eddy viscosity
    The Galerkin model needs a viscosity; ERA5 has none, so the source states an eddy
    viscosity. Default (5e3, 5e3, 1.0) m2/s: horizontally, Richardson's 4/3 law gives about
    4e3 m2/s at the box scale (~150 km) and a Smagorinsky estimate at the 0.25-degree grid
    (~25 km) 1e3-1e4 m2/s; vertically, stratospheric eddy diffusivities are 0.01-1 m2/s (the
    vertical term is negligible either way: ~1 week e-folding over 5 km).

Errors (``ERA5Error``, a ``DatasetError``) name the file, the variable and the problem, and
are raised while reading, before the model is fitted.
"""

from __future__ import annotations

import datetime as _dt
import glob
import logging
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
import xarray as xr

from romexp.data.contract import DatasetError, FlowData, validate_dataset
from romexp.data.grid import trapezoid_widths

log = logging.getLogger(__name__)

R_EARTH = 6371.0e3          # m, mean Earth radius (projection and cell volumes)
G0 = 9.80665                # m s-2, standard gravity (geopotential -> geopotential height)
R_D = 287.05                # J kg-1 K-1, dry air gas constant (omega -> w)
DEFAULT_EDDY_VISCOSITY = (5.0e3, 5.0e3, 1.0)   # m2/s (x, y, z), see the module doc

PAPER_AREA = (50.0, -82.0, 48.0, -80.0)        # [N, W, S, E]: 2 x 2 degrees around 49 N, 81 W
PAPER_LEVELS_HPA = (10, 20, 30, 50, 70, 100, 125)   # the ERA5 levels in [10, 125] hPa

GRIB_SUFFIXES = (".grib", ".grb", ".grib2", ".grb2")

_DIM_ALIASES = {
    "time": ("valid_time", "time"),
    "level": ("pressure_level", "level", "isobaricInhPa", "plev"),
    "latitude": ("latitude", "lat"),
    "longitude": ("longitude", "lon"),
}
_VAR_ALIASES = {
    "u": ("u", "u_component_of_wind"),
    "v": ("v", "v_component_of_wind"),
    "w": ("w", "vertical_velocity"),
    "t": ("t", "temperature"),
    "z": ("z", "geopotential", "gh"),
}
_UNITS = {
    "u": {"m s**-1": 1.0, "m s-1": 1.0, "m/s": 1.0, "m s^-1": 1.0, "m.s-1": 1.0},
    "v": {"m s**-1": 1.0, "m s-1": 1.0, "m/s": 1.0, "m s^-1": 1.0, "m.s-1": 1.0},
    "w": {"Pa s**-1": 1.0, "Pa s-1": 1.0, "Pa/s": 1.0, "Pa s^-1": 1.0, "Pa.s-1": 1.0},
    "t": {"K": 1.0, "kelvin": 1.0, "Kelvin": 1.0},
    # geopotential in m2 s-2, or a geopotential height in m (GRIB 'gh', 'gpm')
    "z": {"m**2 s**-2": 1.0, "m2 s-2": 1.0, "m^2 s^-2": 1.0, "m**2/s**2": 1.0, "m2/s2": 1.0,
          "m": G0, "gpm": G0},
}
_PRESSURE_UNITS = {"hPa": 100.0, "hpa": 100.0, "millibars": 100.0, "millibar": 100.0, "mbar": 100.0,
                   "mb": 100.0, "hectopascal": 100.0, "hectopascals": 100.0, "Pa": 1.0, "pa": 1.0,
                   "pascal": 1.0, "pascals": 1.0}
_DEGREE_UNITS = {"latitude": {"degrees_north", "degree_north", "degrees_N", "degreeN", "degrees", "degree"},
                 "longitude": {"degrees_east", "degree_east", "degrees_E", "degreeE", "degrees", "degree"}}


class ERA5Error(DatasetError):
    """An ERA5 input cannot be used; the message names the file, the variable and the problem."""


def _fail(where: str, var: str | None, what: str) -> None:
    raise ERA5Error(f"{where}: {f'variable {var!r}: ' if var else ''}{what}")


# -- standard atmosphere -------------------------------------------------------------------------

# ICAO standard atmosphere layers: base geopotential altitude (m), base temperature (K),
# lapse rate (K/m), base pressure (Pa). Valid to 71 km (about 0.04 hPa).
_ISA_LAYERS = (
    (0.0, 288.15, -0.0065, 101325.0),
    (11000.0, 216.65, 0.0, 22632.06),
    (20000.0, 216.65, 0.001, 5474.889),
    (32000.0, 228.65, 0.0028, 868.0187),
    (47000.0, 270.65, 0.0, 110.9063),
    (51000.0, 270.65, -0.0028, 66.93887),
    (71000.0, 214.65, -0.002, 3.956420),
)
_ISA_R = 287.05287  # J kg-1 K-1 (R* / M0 of the ICAO definition)


def standard_atmosphere_altitude(p_pa) -> np.ndarray:
    """Geopotential altitude (m) of pressures (Pa) in the ICAO standard atmosphere (0 to 71 km)."""
    p = np.atleast_1d(np.asarray(p_pa, dtype=float))
    if np.any(~np.isfinite(p)) or np.any(p <= _ISA_LAYERS[-1][3]) or np.any(p > 1.2e5):
        raise ValueError(f"pressures {p.tolist()} Pa outside the standard atmosphere's range "
                         f"({_ISA_LAYERS[-1][3]:g} Pa, 120000 Pa]")
    out = np.empty_like(p)
    for i, pi in enumerate(p):
        k = max(j for j, layer in enumerate(_ISA_LAYERS) if pi <= layer[3] or j == 0)
        hb, tb, lapse, pb = _ISA_LAYERS[k]
        if lapse == 0.0:
            out[i] = hb - _ISA_R * tb / G0 * np.log(pi / pb)
        else:
            out[i] = hb + tb / lapse * ((pi / pb) ** (-lapse * _ISA_R / G0) - 1.0)
    return out


def project(lat, lon, lat0: float, lon0: float) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) in m of (lat, lon) in degrees: local equirectangular about (lat0, lon0)."""
    x = R_EARTH * np.cos(np.deg2rad(lat0)) * np.deg2rad(np.asarray(lon, float) - lon0)
    y = R_EARTH * np.deg2rad(np.asarray(lat, float) - lat0)
    return x, y


def cell_volumes(lat: np.ndarray, lon: np.ndarray, alt: np.ndarray) -> np.ndarray:
    """R^2 cos(lat) dlambda dphi dz (m3), trapezoid widths; lat, lon in degrees, alt in m; (z, y, x)."""
    wphi = trapezoid_widths(np.deg2rad(lat), periodic=False)
    wlam = trapezoid_widths(np.deg2rad(lon), periodic=False)
    wz = trapezoid_widths(alt, periodic=False)
    horiz = R_EARTH**2 * (np.cos(np.deg2rad(lat)) * wphi)[:, None] * wlam[None, :]
    return wz[:, None, None] * horiz[None]


# -- reading one file ----------------------------------------------------------------------------

def expand_paths(paths) -> list[Path]:
    """Files of ``paths``: a path, a glob, a folder (its .nc/.grib files) or a list of those."""
    if paths is None or (isinstance(paths, str) and not paths.strip()):
        raise ERA5Error("data.paths: not set; give the ERA5 files, e.g. data.paths='era5/*.nc' "
                        "(download them with romexp-era5)")
    items = [paths] if isinstance(paths, (str, os.PathLike)) else list(paths)
    out: list[Path] = []
    for item in items:
        s = os.path.expanduser(str(item))
        if any(ch in s for ch in "*?["):
            hits = sorted(glob.glob(s))
            if not hits:
                raise ERA5Error(f"data.paths: {item!r} matches no file")
            out.extend(Path(h) for h in hits if Path(h).is_file())
        elif Path(s).is_dir():
            hits = sorted(p for p in Path(s).iterdir() if p.suffix in (".nc", ".nc4", *GRIB_SUFFIXES))
            if not hits:
                raise ERA5Error(f"data.paths: folder {item!r} holds no .nc or .grib file")
            out.extend(hits)
        elif Path(s).is_file():
            out.append(Path(s))
        else:
            raise ERA5Error(f"data.paths: {item!r} does not exist")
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
        _fail(str(path), None, "is a zip archive (the CDS zips multi-file requests); unzip it and "
                               "give the .nc files inside")
    if path.suffix.lower() in GRIB_SUFFIXES or magic == b"GRIB":
        try:
            import cfgrib  # noqa: F401
        except ImportError:
            _fail(str(path), None, "is a GRIB file and cfgrib is not installed; pip install cfgrib, "
                                   "or download NetCDF (romexp-era5 does)")
        engine = "cfgrib"
    else:
        engine = None
    try:
        kw = {"backend_kwargs": {"indexpath": ""}} if engine == "cfgrib" else {}   # no .idx files
        return xr.open_dataset(path, engine=engine, mask_and_scale=True, decode_times=True, **kw)
    except Exception as exc:
        _fail(str(path), None, f"cannot be read as {'GRIB' if engine else 'NetCDF'}: "
                               f"{type(exc).__name__}: {exc}")
    raise AssertionError  # unreachable


def _merge_expver(ds: xr.Dataset) -> xr.Dataset:
    """Legacy files mixing ERA5 and ERA5T carry an ``expver`` dim: take the first value present."""
    parts = [ds.isel(expver=i, drop=True) for i in range(ds.sizes["expver"])]
    out = parts[0]
    for p in parts[1:]:
        out = out.combine_first(p)
    return out


def _find_dim(ds: xr.Dataset, where: str, canon: str) -> str:
    for name in _DIM_ALIASES[canon]:
        if name in ds.dims:
            return name
    _fail(where, None, f"no {canon} dimension (looked for {', '.join(_DIM_ALIASES[canon])}; the "
                       f"file has dims {dict(ds.sizes)}); expected an ERA5 pressure-level file")
    raise AssertionError


def _check_monotonic(values: np.ndarray, where: str, name: str) -> None:
    d = np.diff(values.astype("float64") if values.dtype.kind != "M" else values.astype("int64"))
    if d.size and not (np.all(d > 0) or np.all(d < 0)):
        i = int(np.flatnonzero(d <= 0)[0] if d[0] > 0 else np.flatnonzero(d >= 0)[0])
        kind = "repeats a value" if d[i] == 0 else "is not monotonic"
        _fail(where, name, f"coordinate {kind} (index {i}: {values[i]} then {values[i + 1]}); "
                           "coordinates must be strictly increasing or decreasing")


@dataclass
class _Selection:
    area: tuple[float, float, float, float] | None
    levels_hpa: tuple[float, ...] | None
    hours: tuple[int, ...] | None
    dates: frozenset | None


def _read_file(path: Path, sel: _Selection) -> xr.Dataset | None:
    """One file, normalized: dims (time, level [Pa, decreasing], latitude [increasing],
    longitude [increasing]); variables u, v and those of w, t, z present, lazily indexed.
    Coordinates and units are checked here; values are loaded later. None: no selected time."""
    where = str(path)
    ds = _open(path)
    if "expver" in ds.dims:
        ds = _merge_expver(ds)
    names = {c: _find_dim(ds, where, c) for c in _DIM_ALIASES}
    ds = ds.rename({v: k for k, v in names.items() if v != k})
    for extra in [d for d in ds.dims if d not in _DIM_ALIASES]:
        if ds.sizes[extra] != 1:
            _fail(where, None, f"has an extra dimension {extra!r} of size {ds.sizes[extra]} "
                               "(an ensemble?); select one member first")
        ds = ds.isel({extra: 0}, drop=True)
    found = {}
    for canon, aliases in _VAR_ALIASES.items():
        for a in aliases:
            if a in ds.data_vars:
                found[canon] = a
                break
    for req in ("u", "v"):
        if req not in found:
            _fail(where, req, f"missing (the file has {sorted(map(str, ds.data_vars))}); the eastward "
                              "and northward winds u and v are required")
    ds = ds[[found[c] for c in found]].rename({found[c]: c for c in found if found[c] != c})
    ds = ds.reset_coords(drop=True)
    for c in found:
        if set(ds[c].dims) != set(_DIM_ALIASES):
            _fail(where, c, f"has dims {ds[c].dims}; expected (time, level, latitude, longitude)")
        units = ds[c].attrs.get("units")
        if units is not None and units not in _UNITS[c]:
            _fail(where, c, f"has units {units!r}; expected {sorted(_UNITS[c])[0]!r} "
                            f"(one of {sorted(_UNITS[c])})")

    # coordinates
    t = np.asarray(ds["time"].values)
    if t.dtype.kind != "M":
        _fail(where, names["time"], f"time coordinate was not decoded to dates (dtype {t.dtype}, "
                                    f"units {ds['time'].attrs.get('units')!r}); expected CF time units")
    for canon in ("time", "level", "latitude", "longitude"):
        _check_monotonic(np.asarray(ds[canon].values), where, names[canon])
    for canon in ("latitude", "longitude"):
        units = ds[canon].attrs.get("units")
        if units is not None and units not in _DEGREE_UNITS[canon]:
            _fail(where, names[canon], f"coordinate has units {units!r}; expected degrees "
                                       f"({sorted(_DEGREE_UNITS[canon])[0]})")
    lat = np.asarray(ds["latitude"].values, float)
    if np.any(np.abs(lat) > 90):
        _fail(where, names["latitude"], f"coordinate has values outside [-90, 90]: {lat.min()}..{lat.max()}")
    punits = ds["level"].attrs.get("units")
    if punits is None:
        _fail(where, names["level"], "pressure coordinate has no units attribute; expected 'hPa' "
                                     "(or 'Pa'); set ds[...].attrs['units']")
    if punits not in _PRESSURE_UNITS:
        _fail(where, names["level"], f"pressure coordinate has units {punits!r}; expected hPa "
                                     f"(millibars) or Pa")
    p_pa = np.asarray(ds["level"].values, float) * _PRESSURE_UNITS[punits]
    if np.any(p_pa <= 0) or np.any(p_pa > 1.2e5):
        _fail(where, names["level"], f"pressure values {np.round(p_pa / 100, 3).tolist()} hPa are not "
                                     f"atmospheric pressures (units {punits!r} wrong?)")
    ds = ds.assign_coords(level=("level", p_pa))

    # longitudes around the area's centre (or in [-180, 180))
    lon = np.asarray(ds["longitude"].values, float)
    if sel.area is not None:
        n, w, s, e = sel.area
        if e < w:
            e += 360.0
        ref = (w + e) / 2
    else:
        ref = 0.0 if lon.max() > 180 else None
    if ref is not None:
        lon = (lon - ref + 180.0) % 360.0 - 180.0 + ref
    ds = ds.assign_coords(longitude=("longitude", lon), latitude=("latitude", lat))   # float64
    ds = ds.sortby(["latitude", "longitude"]).sortby("level", ascending=False).sortby("time")
    if np.any(np.diff(ds["longitude"].values) <= 0):
        _fail(where, names["longitude"], "coordinate repeats a longitude after wrapping to 360 degrees")

    # subsetting
    if sel.area is not None:
        n, w, s, e = sel.area
        if e < w:
            e += 360.0
        la, lo = ds["latitude"].values, ds["longitude"].values
        ds = ds.isel(latitude=np.flatnonzero((la >= s - 1e-6) & (la <= n + 1e-6)),
                     longitude=np.flatnonzero((lo >= w - 1e-6) & (lo <= e + 1e-6)))
        for canon in ("latitude", "longitude"):
            if ds.sizes[canon] < 2:
                _fail(where, names[canon], f"the area [N, W, S, E] = {list(sel.area)} keeps "
                                           f"{ds.sizes[canon]} {canon} point(s) of the file "
                                           f"({la.min() if canon == 'latitude' else lo.min():g} to "
                                           f"{la.max() if canon == 'latitude' else lo.max():g}); at least 2 "
                                           "are needed: check data.area")
    if sel.levels_hpa is not None:
        have = np.asarray(ds["level"].values) / 100.0
        idx = []
        for lev in sel.levels_hpa:
            hit = np.flatnonzero(np.isclose(have, lev, rtol=0, atol=1e-6))
            if not hit.size:
                _fail(where, names["level"], f"pressure level {lev:g} hPa requested by data.levels_hpa is "
                                             f"not in the file (it has {np.round(have, 3).tolist()} hPa)")
            idx.append(int(hit[0]))
        ds = ds.isel(level=sorted(set(idx)))
    for canon, what in (("level", "pressure level"), ("latitude", "latitude"), ("longitude", "longitude")):
        if ds.sizes[canon] < 2:
            _fail(where, names[canon], f"{ds.sizes[canon]} {what}(s) selected; at least 2 are needed "
                                       "(the model is 3-D)")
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
    return ds.transpose("time", "level", "latitude", "longitude").assign_attrs(
        file=where, time_name=names["time"], level_name=names["level"])


def _load_checked(ds: xr.Dataset) -> xr.Dataset:
    """Load the values as float64 and reject NaN / infinite values (naming where the first is)."""
    where = ds.attrs["file"]
    out = {}
    for var in ds.data_vars:
        a = np.asarray(ds[var].values, dtype=float)
        bad = ~np.isfinite(a)
        if bad.any():
            i = np.unravel_index(int(np.flatnonzero(bad)[0]), a.shape)
            first = (f"first at time {np.datetime_as_string(ds['time'].values[i[0]], unit='m')}, "
                     f"{ds['level'].values[i[1]] / 100:g} hPa, lat {ds['latitude'].values[i[2]]:g}, "
                     f"lon {ds['longitude'].values[i[3]]:g}")
            _fail(where, var, f"has {int(bad.sum())} NaN or missing value(s) in the selected domain "
                              f"({first}); crop the area, levels or times, or fill them")
        out[var] = (("time", "level", "latitude", "longitude"), a)
    res = xr.Dataset(out, coords={c: ds[c].values for c in ("time", "level", "latitude", "longitude")},
                     attrs={k: ds.attrs[k] for k in ("file", "time_name", "level_name")})
    ds.close()
    return res


def _same_axes(a: xr.Dataset, b: xr.Dataset) -> None:
    for c in ("level", "latitude", "longitude"):
        ca, cb = a[c].values, b[c].values
        if ca.shape != cb.shape or not np.allclose(ca, cb, rtol=0, atol=1e-6 * max(1.0, np.abs(ca).max())):
            show = (lambda v: np.round(v / 100, 3).tolist()) if c == "level" else (lambda v: np.round(v, 4).tolist())
            _fail(f"{b.attrs['file']}", c, f"coordinate differs from {a.attrs['file']} ({show(cb)} vs "
                                           f"{show(ca)}{' hPa' if c == 'level' else ''}); all files must "
                                           "share one grid (use data.area / data.levels_hpa to cut them alike)")


def _combine(parts: list[xr.Dataset]) -> xr.Dataset:
    ref = parts[0]
    common = set(ref.data_vars)
    for p in parts[1:]:
        _same_axes(ref, p)
        common &= set(p.data_vars)
    for p in parts:
        dropped = sorted(set(p.data_vars) - common)
        if dropped:
            log.warning("ERA5: %s dropped from %s: not in every file", ", ".join(dropped), p.attrs["file"])
    parts = [p[sorted(common, key="uvwtz".index)].assign_coords(file_id=("time", np.full(p.sizes["time"], i)),
                                                               level=ref["level"].values,
                                                               latitude=ref["latitude"].values,
                                                               longitude=ref["longitude"].values)
             for i, p in enumerate(parts)]
    ds = xr.concat(parts, dim="time", combine_attrs="drop")
    ds = ds.isel(time=np.argsort(ds["time"].values, kind="stable"))
    t, files = ds["time"].values, ds["file_id"].values
    dup = np.flatnonzero(np.diff(t) == np.timedelta64(0))
    if dup.size:
        i = int(dup[0])
        a, b = parts[files[i]].attrs["file"], parts[files[i + 1]].attrs["file"]
        where = a if a == b else f"{a} and {b}"
        _fail(where, "time", f"{np.datetime_as_string(t[i], unit='m')} appears twice; give each time once")
    ds.attrs["files"] = [p.attrs["file"] for p in parts]
    ds.attrs["time_name"], ds.attrs["level_name"] = ref.attrs["time_name"], ref.attrs["level_name"]
    return ds


# -- the source ----------------------------------------------------------------------------------

def _parse_date(s, key: str) -> np.datetime64:
    try:
        return np.datetime64(_dt.date.fromisoformat(str(s)), "D")
    except ValueError:
        raise ERA5Error(f"data.{key}: {s!r} is not a date 'YYYY-MM-DD'") from None


class ERA5Source:
    """ERA5 pressure-level winds from files, split by dates into train and test spans.

    paths: a file, a glob, a folder, or a list of them (NetCDF; GRIB with cfgrib).
    area: [N, W, S, E] in degrees to cut (None: the files' whole area).
    levels_hpa: pressure levels to keep (None: all levels of the files).
    train_dates, test_dates: lists of 'YYYY-MM-DD'. Default: the last date is the test span,
        the other dates the training span; with only one of them given, the other is the rest
        (test: the last remaining date).
    hours: UTC hours to keep (None: all).
    eddy_viscosity_m2ps: (nu_x, nu_y, nu_z) written as the viscosity attributes the Galerkin
        model reads (see the module doc for the default).
    vertical_wind: keep w (converted to m/s) when the files allow it.
    check_radius_km, check_altitudes_km, check_duration_h: what the scenario needs (the config
        passes ${scenario.*}); checked against the data before the model is fitted.
    """

    def __init__(self, paths, area: Sequence[float] | None = None, levels_hpa: Sequence[float] | None = None,
                 train_dates: Sequence[str] | None = None, test_dates: Sequence[str] | None = None,
                 hours: Sequence[int] | None = None,
                 eddy_viscosity_m2ps: Sequence[float] = DEFAULT_EDDY_VISCOSITY, vertical_wind: bool = True,
                 check_radius_km: float | None = None, check_altitudes_km: Sequence[float | None] | None = None,
                 check_duration_h: float | None = None):
        self.paths = paths
        self.area = None if area is None else tuple(float(a) for a in area)
        if self.area is not None:
            if len(self.area) != 4:
                raise ERA5Error(f"data.area={list(area)}: expected [N, W, S, E] in degrees")
            n, w, s, e = self.area
            if not (-90 <= s < n <= 90):
                raise ERA5Error(f"data.area={list(area)}: expected [N, W, S, E] with S < N (degrees)")
        self.levels_hpa = None if levels_hpa is None else tuple(float(x) for x in levels_hpa)
        if self.levels_hpa is not None and len(set(self.levels_hpa)) < 2:
            raise ERA5Error(f"data.levels_hpa={list(levels_hpa)}: at least 2 distinct levels are needed")
        self.train_dates = None if train_dates is None else [_parse_date(d, "train_dates") for d in train_dates]
        self.test_dates = None if test_dates is None else [_parse_date(d, "test_dates") for d in test_dates]
        if self.train_dates and self.test_dates and set(self.train_dates) & set(self.test_dates):
            both = sorted(set(self.train_dates) & set(self.test_dates))
            raise ERA5Error(f"data.train_dates and data.test_dates share {[str(d) for d in both]}")
        self.hours = None if hours is None else tuple(int(h) for h in hours)
        if self.hours is not None and any(not 0 <= h <= 23 for h in self.hours):
            raise ERA5Error(f"data.hours={list(hours)}: UTC hours must lie in 0..23")
        nu = np.asarray(eddy_viscosity_m2ps, dtype=float).reshape(-1)
        if nu.size != 3 or np.any(~np.isfinite(nu)) or np.any(nu < 0):
            raise ERA5Error(f"data.eddy_viscosity_m2ps={list(np.atleast_1d(eddy_viscosity_m2ps))}: "
                            "expected three values (x, y, z) >= 0 in m2/s")
        self.eddy_viscosity_m2ps = tuple(nu.tolist())
        self.vertical_wind = bool(vertical_wind)
        self.check_radius_km = check_radius_km
        self.check_altitudes_km = check_altitudes_km
        self.check_duration_h = check_duration_h

    # -- pipeline ---------------------------------------------------------------------------------
    def read(self) -> xr.Dataset:
        """All files checked, cut and joined: dims (time, level, latitude, longitude), raw ERA5 units."""
        files = expand_paths(self.paths)
        dates = None
        if self.train_dates is not None and self.test_dates is not None:
            dates = frozenset(str(d) for d in (*self.train_dates, *self.test_dates))
        sel = _Selection(self.area, self.levels_hpa, self.hours, dates)
        lazy = [p for p in (_read_file(f, sel) for f in files) if p is not None]
        names = ", ".join(map(str, files[:3])) + (f" and {len(files) - 3} more" if len(files) > 3 else "")
        if not lazy:
            _fail(names, "time", "no time step left after selecting data.hours / dates")
        ref = lazy[0]
        for p in lazy[1:]:
            _same_axes(ref, p)
        self._check_extent(ref, names)
        ds = _combine([_load_checked(p) for p in lazy])
        if ds.sizes["time"] < 2:
            _fail(names, ds.attrs["time_name"], f"a single time step ({np.datetime_as_string(ds['time'].values[0], unit='m')}); "
                                 "at least 2 are needed (hourly snapshots over several days)")
        return ds

    def _check_extent(self, ds: xr.Dataset, names: str) -> None:
        lat, lon = ds["latitude"].values, ds["longitude"].values
        if self.check_radius_km is None:
            return
        lat0 = (lat[0] + lat[-1]) / 2
        x, _ = project(lat, lon, lat0, (lon[0] + lon[-1]) / 2)
        _, y = project(lat, lon, lat0, 0.0)
        wx, wy = (x[-1] - x[0]) / 1e3, (y[-1] - y[0]) / 1e3
        half = min(wx, wy) / 2
        if float(self.check_radius_km) >= half:
            var = "longitude" if wx <= wy else "latitude"
            _fail(names, var, f"the domain (lat {lat[0]:g} to {lat[-1]:g}, lon {lon[0]:g} to {lon[-1]:g}) is "
                              f"{wx:.0f} km x {wy:.0f} km: its half-width {half:.0f} km is not larger than "
                              f"scenario.radius_km={self.check_radius_km:g}; enlarge data.area or lower the radius")

    def altitudes(self, ds: xr.Dataset) -> tuple[np.ndarray, str]:
        """Altitude (m) of each level of ``ds`` (read()), and where it came from."""
        p = ds["level"].values
        if "z" in ds:
            alt = ds["z"].mean(("time", "latitude", "longitude")).values / G0
            src = "geopotential"
            if np.any(np.diff(alt) <= 0):
                _fail(", ".join(ds.attrs["files"][:3]), "z", f"mean geopotential height "
                      f"{np.round(alt).tolist()} m does not increase as pressure decreases "
                      f"({np.round(p / 100, 3).tolist()} hPa)")
        else:
            alt = standard_atmosphere_altitude(p)
            src = "standard_atmosphere"
        return alt, src

    def load(self) -> FlowData:
        ds = self.read()
        alt, alt_src = self.altitudes(ds)
        names = ", ".join(ds.attrs["files"][:3]) + (" ..." if len(ds.attrs["files"]) > 3 else "")
        if self.check_altitudes_km is not None:
            lo, hi = alt[0] / 1e3, alt[-1] / 1e3
            for a in self.check_altitudes_km:
                if a is not None and not lo - 1e-6 <= float(a) <= hi + 1e-6:
                    _fail(names, ds.attrs["level_name"], f"the levels {np.round(ds['level'].values / 100, 3).tolist()} hPa span "
                                          f"{lo:.2f} to {hi:.2f} km ({alt_src.replace('_', ' ')}); the scenario's "
                                          f"altitude {float(a):g} km is outside it: add levels (data.levels_hpa) "
                                          "or change the scenario's altitudes")
        comps = ["u", "v"]
        if "w" in ds:
            if not self.vertical_wind:
                log.info("ERA5: vertical wind dropped (data.vertical_wind=false)")
            elif "t" not in ds:
                log.info("ERA5: vertical velocity w (Pa/s) dropped: temperature t is needed to convert it "
                         "to m/s (w = -omega R_d T / (p g)); the model uses u and v only")
            else:
                comps.append("w")
        else:
            log.info("ERA5: no vertical velocity in the files; the model uses u and v only")

        dates = np.unique(ds["time"].values.astype("datetime64[D]"))
        train, test = self._split(dates, names)
        lat, lon = ds["latitude"].values, ds["longitude"].values
        lat0, lon0 = float((lat[0] + lat[-1]) / 2), float((lon[0] + lon[-1]) / 2)
        x, _ = project(lat0, lon, lat0, lon0)
        _, y = project(lat, lon0, lat0, lon0)
        vol = cell_volumes(lat, lon, alt)
        t_all = ds["time"].values
        dt = np.median(np.diff(t_all).astype("timedelta64[s]").astype(float))
        spans = {}
        for key, span_dates in (("train", train), ("test", test)):
            mask = np.isin(t_all.astype("datetime64[D]"), span_dates)
            sub = ds.isel(time=np.flatnonzero(mask))
            if sub.sizes["time"] < 2:
                _fail(names, "time", f"the {key} span ({', '.join(map(str, span_dates))}) has "
                                     f"{sub.sizes['time']} time step(s); at least 2 are needed")
            spans[key] = self._contract(sub, comps, x, y, alt, vol, lat, lon, lat0, lon0, dt, alt_src, span_dates)
            validate_dataset(spans[key], f"ERA5 {key} span ({names})")
        segs_test = int(spans["test"]["segment"].values.max()) + 1
        if segs_test > 1:
            log.warning("ERA5: the test span (%s) has %d separate pieces; the closed loop runs from its start "
                        "and interpolates the truth across the gaps: choose contiguous test dates",
                        ", ".join(map(str, test)), segs_test)
        if self.check_duration_h is not None:
            span_h = float(spans["test"]["time"].values[-1]) / 3600.0
            if span_h + 1e-6 < float(self.check_duration_h):
                short = span_h + dt / 3600.0 + 1e-6 < float(self.check_duration_h)
                log.log(logging.WARNING if short else logging.INFO, "ERA5: the test span covers %.1f h, less than scenario.duration_h=%g: the truth is "
                            "held at its last snapshot for the rest", span_h, float(self.check_duration_h))
        log.info("ERA5: %d file(s), %d x %d x %d grid (lat x lon x levels %s hPa), train %d dates / %d snapshots, "
                 "test %s, w %s, altitude from %s", len(ds.attrs["files"]), lat.size, lon.size, alt.size,
                 np.round(ds["level"].values / 100, 3).tolist(), len(train), spans["train"].sizes["time"],
                 ", ".join(map(str, test)), "kept" if "w" in comps else "dropped", alt_src.replace("_", " "))
        return FlowData(train=spans["train"], test=spans["test"])

    def _split(self, dates: np.ndarray, names: str) -> tuple[np.ndarray, np.ndarray]:
        dates = np.asarray(dates, dtype="datetime64[D]")
        req_train = None if self.train_dates is None else np.array(sorted(self.train_dates), dtype="datetime64[D]")
        req_test = None if self.test_dates is None else np.array(sorted(self.test_dates), dtype="datetime64[D]")
        for key, req in (("train_dates", req_train), ("test_dates", req_test)):
            if req is not None:
                missing = req[~np.isin(req, dates)]
                if missing.size:
                    _fail(names, "time", f"data.{key} {[str(d) for d in missing]} not in the files (they hold "
                                         f"{[str(d) for d in dates]})")
        if req_test is not None:
            test = req_test
        else:
            rest = dates if req_train is None else dates[~np.isin(dates, req_train)]
            if not rest.size:
                _fail(names, "time", "no date left for the test span; set data.test_dates")
            test = rest[-1:]
        train = req_train if req_train is not None else dates[~np.isin(dates, test)]
        if train.size == 0:
            _fail(names, "time", f"the files hold only {[str(d) for d in dates]}, all used for testing; "
                                 "give at least two dates (train and test)")
        return train, test

    def _contract(self, ds, comps, x, y, alt, vol, lat, lon, lat0, lon0, dt, alt_src, span_dates) -> xr.Dataset:
        t = ds["time"].values
        t0 = t[0]
        ts = (t - t0).astype("timedelta64[ms]").astype(float) / 1e3
        seg = np.concatenate([[0], np.cumsum(np.diff(ts) > 1.5 * dt)]).astype("int64")
        p = ds["level"].values
        data = {}
        long = {"u": "eastward wind", "v": "northward wind", "w": "upward wind"}
        for c in comps:
            if c == "w":
                a = -ds["w"].values * R_D * ds["t"].values / (p[None, :, None, None] * G0)
            else:
                a = ds[c].values
            data[c] = (("time", "z", "y", "x"), np.asarray(a, float), {"units": "m s-1", "long_name": long[c]})
        data["cell_volume"] = (("z", "y", "x"), vol, {"units": "m3", "long_name": "true cell volume "
                                                      "R^2 cos(lat) dlambda dphi dz (trapezoid widths)"})
        nu = self.eddy_viscosity_m2ps
        attrs = {
            "t0": np.datetime_as_string(t0, unit="s"),
            "source": "era5",
            "lat0": lat0, "lon0": lon0,
            "projection": (f"local equirectangular about lat0={lat0:g}, lon0={lon0:g} degrees: "
                           f"x = R cos(lat0) (lon - lon0) pi/180, y = R (lat - lat0) pi/180, R = {R_EARTH:g} m"),
            "altitude_source": alt_src,
            "dates": ",".join(str(d) for d in span_dates),
            "files": ",".join(Path(ds.attrs["files"][i]).name for i in np.unique(ds["file_id"].values)),
            "viscosity_x": nu[0], "viscosity_y": nu[1], "viscosity_z": nu[2],
        }
        coords = {
            "time": ("time", ts, {"units": "s", "long_name": f"seconds since {attrs['t0']}"}),
            "segment": ("time", seg),
            "z": ("z", np.asarray(alt, float), {"units": "m", "long_name": "altitude (geopotential height)"}),
            "y": ("y", np.asarray(y, float), {"units": "m", "long_name": "northward distance from lat0"}),
            "x": ("x", np.asarray(x, float), {"units": "m", "long_name": "eastward distance from lon0"}),
            "lat": ("y", np.asarray(lat, float), {"units": "degrees_north"}),
            "lon": ("x", np.asarray(lon, float), {"units": "degrees_east"}),
            "pressure": ("z", np.asarray(p, float), {"units": "Pa"}),
        }
        return xr.Dataset(data, coords=coords, attrs=attrs)
