"""ERA5 pressure-level winds from the user's files, as contract datasets (``romexp.data.contract``).

Input
    NetCDF files as the Copernicus Climate Data Store delivers them (``romexp-era5`` fetches
    them), in the current or the legacy layout, other NWP files on pressure levels, and GRIB
    through cfgrib (``pip install 'romexp[era5]'``); see ``romexp.data.era5_read`` for the
    layouts, aliases and units. Files are joined along time. Variables: ``u``, ``v`` (m/s,
    required); ``w`` (omega, Pa/s), ``t`` (K), ``z`` (geopotential m2 s-2, or ``gh`` in gpm),
    optional; w and t are not even read with ``vertical_wind=false``.
    Forecast (``forecast_paths``, the same layouts): paired with the truth by valid time on the
    same grid (``romexp.data.era5_forecast``).

Output (the contract: dims (time, z, y, x), coordinates in m and s)
    Projection: local equirectangular about the domain centre (lat0, lon0), the midpoint of the
    selected latitude and longitude ranges (``romexp.data.era5_geometry``); it keeps the grid
    rectilinear, the east-west metric exact at lat0 and off by cos(lat)/cos(lat0) - 1 elsewhere
    (about +-2 % at +-1 degree around 49 N). ``lat`` (on y) and ``lon`` (on x) stay as auxiliary
    coordinates.
    Altitude of each pressure level: the mean over the domain and all times of z / g
    (g = 9.80665 m s-2, so a geopotential height) when ``z`` is present, else the ICAO
    standard atmosphere. The level pressure (Pa) is kept as the auxiliary coordinate
    ``pressure`` on z; z increases, so pressure decreases.
    Vertical wind: w = -omega R_d T / (p g) (hydrostatic) when ``t`` is present; without ``t``
    the vertical wind is dropped (logged).
    Quadrature: ``cell_volume`` = R^2 cos(lat) dlambda dphi dz with trapezoid widths.
    Time: seconds since ``attrs['t0']``, the first time of each span (ISO string). The
    ``segment`` coordinate numbers the contiguous pieces: a gap larger than 1.5 sampling
    steps starts a new one (and, for sources of separate episodes, a new file does), so
    snapshot POD uses all of them and time derivatives stay inside a segment.
    Forecast (when given): ``forecast_u``, ``forecast_v`` (``forecast_w`` with w), m/s, on the
    same dims; its issue time in s since t0 as the attribute ``forecast_issue_time`` when the
    span has one, else as the per-time coordinate ``forecast_issue``.
    Steady (``steady=true``): the test span is the test's first snapshot held over
    ``check_duration_h`` (the scenario's duration) at the data's sampling step; ``attrs['steady']=1``.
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
import logging
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from romexp.data.contract import FlowData, validate_dataset
from romexp.data.era5_forecast import check_forecast_grid, forecast_for, issue_times
from romexp.data.era5_geometry import G0, R_D, R_EARTH, cell_volumes, omega_to_w, project, standard_atmosphere_altitude
from romexp.data.era5_read import MIN_POINTS, ERA5Error, Selection, expand_paths, fail, read_all, when

__all__ = [
    "G0",
    "PAPER_AREA",
    "PAPER_LEVELS_HPA",
    "R_D",
    "R_EARTH",
    "ERA5Error",
    "ERA5Source",
    "cell_volumes",
    "expand_paths",
    "project",
    "standard_atmosphere_altitude",
]

log = logging.getLogger(__name__)

DEFAULT_EDDY_VISCOSITY = (5.0e3, 5.0e3, 1.0)  # m2/s (x, y, z), see the module doc

PAPER_AREA = (50.0, -82.0, 48.0, -80.0)  # [N, W, S, E]: 2 x 2 degrees around 49 N, 81 W
PAPER_LEVELS_HPA = (10, 20, 30, 50, 70, 100, 125)  # the ERA5 levels in [10, 125] hPa

_fail = fail


def altitude_checks(check) -> list[tuple[str | None, float | None]]:
    """(config key, altitude km) of check_altitudes_km: a mapping {start_alt_km: 22, ...} names
    scenario.start_alt_km (a key with a dot is kept as given); a plain list names no key."""
    if isinstance(check, Mapping):
        return [(k if "." in str(k) else f"scenario.{k}", v) for k, v in check.items()]
    return [(None, v) for v in check]


def _parse_date(s, key: str) -> np.datetime64:
    try:
        return np.datetime64(_dt.date.fromisoformat(str(s)), "D")
    except ValueError:
        raise ERA5Error(f"data.{key}: {s!r} is not a date 'YYYY-MM-DD'") from None


def _seconds(t, t0) -> np.ndarray:
    return (np.asarray(t, "datetime64[ms]") - np.datetime64(t0, "ms")).astype("timedelta64[ms]").astype(float) / 1e3


class ERA5Source:
    """ERA5 pressure-level winds from files, split by dates into train and test spans.

    paths: a file, a glob, a folder, or a list of them (NetCDF; GRIB with cfgrib).
    forecast_paths: the same for a forecast of the same wind on the same grid (None: no forecast).
    area: [N, W, S, E] in degrees to cut (None: the files' whole area).
    levels_hpa: pressure levels to keep (None: all levels of the files).
    train_dates, test_dates: lists of 'YYYY-MM-DD'. Default: the last date is the test span,
        the other dates the training span; with only one of them given, the other is the rest
        (test: the last remaining date).
    hours: UTC hours to keep (None: all).
    eddy_viscosity_m2ps: (nu_x, nu_y, nu_z) written as the viscosity attributes the Galerkin
        model reads (see the module doc for the default).
    vertical_wind: keep w (converted to m/s) when the files allow it; false: w and t are not read.
    steady: hold the test span's first snapshot over check_duration_h (a steady wind).
    check_radius_km, check_altitudes_km, check_duration_h: what the scenario needs (the config
        passes ${scenario.*}); checked against the data before the model is fitted.
        check_altitudes_km maps scenario keys to altitudes ({start_alt_km: 22.0, ...}: an error
        names scenario.start_alt_km) or is a plain list of altitudes.
    """

    segment_by_file = False  # sources of separate episodes (one per file) set True

    def __init__(
        self,
        paths,
        area: Sequence[float] | None = None,
        levels_hpa: Sequence[float] | None = None,
        train_dates: Sequence[str] | None = None,
        test_dates: Sequence[str] | None = None,
        hours: Sequence[int] | None = None,
        eddy_viscosity_m2ps: Sequence[float] = DEFAULT_EDDY_VISCOSITY,
        vertical_wind: bool = True,
        check_radius_km: float | None = None,
        check_altitudes_km: Mapping[str, float | None] | Sequence[float | None] | None = None,
        check_duration_h: float | None = None,
        forecast_paths=None,
        steady: bool = False,
    ):
        self.paths = paths
        self.forecast_paths = forecast_paths if forecast_paths not in ("", []) else None
        self.area: tuple[float, ...] | None = None
        if area is not None:
            self.area = tuple(float(a) for a in area)
            if len(self.area) != 4:
                raise ERA5Error(f"data.area={list(area)}: expected [N, W, S, E] in degrees")
            n, _w, s, _e = self.area
            if not (-90 <= s < n <= 90):
                raise ERA5Error(f"data.area={list(area)}: expected [N, W, S, E] with S < N (degrees)")
        self.levels_hpa: tuple[float, ...] | None = None
        if levels_hpa is not None:
            self.levels_hpa = tuple(float(x) for x in levels_hpa)
            if len(set(self.levels_hpa)) < MIN_POINTS:
                raise ERA5Error(
                    f"data.levels_hpa={list(levels_hpa)}: at least {MIN_POINTS} distinct levels are "
                    "needed (the Galerkin model takes second-order derivatives in altitude)"
                )
        self.train_dates = None if train_dates is None else [_parse_date(d, "train_dates") for d in train_dates]
        self.test_dates = None if test_dates is None else [_parse_date(d, "test_dates") for d in test_dates]
        if self.train_dates and self.test_dates and set(self.train_dates) & set(self.test_dates):
            both = sorted(set(self.train_dates) & set(self.test_dates))
            raise ERA5Error(f"data.train_dates and data.test_dates share {[str(d) for d in both]}")
        self.hours: tuple[int, ...] | None = None
        if hours is not None:
            self.hours = tuple(int(h) for h in hours)
            if any(not 0 <= h <= 23 for h in self.hours):
                raise ERA5Error(f"data.hours={list(hours)}: UTC hours must lie in 0..23")
        nu = np.asarray(eddy_viscosity_m2ps, dtype=float).reshape(-1)
        if nu.size != 3 or np.any(~np.isfinite(nu)) or np.any(nu < 0):
            raise ERA5Error(
                f"data.eddy_viscosity_m2ps={list(np.atleast_1d(eddy_viscosity_m2ps))}: "
                "expected three values (x, y, z) >= 0 in m2/s"
            )
        self.eddy_viscosity_m2ps = tuple(nu.tolist())
        self.vertical_wind = bool(vertical_wind)
        self.steady = bool(steady)
        self.check_radius_km = check_radius_km
        self.check_altitudes_km = check_altitudes_km
        self.check_duration_h = check_duration_h
        if self.steady and (check_duration_h is None or not float(check_duration_h) > 0):
            raise ERA5Error(
                "data.steady=true holds the test snapshot over the scenario's duration: set "
                f"data.check_duration_h > 0 (got {check_duration_h!r}; the config passes "
                "${scenario.duration_h})"
            )

    # -- pipeline ---------------------------------------------------------------------------------
    def cache_inputs(self) -> list[Path]:
        """The files ``load`` reads (truth, then forecast), the input of the data cache's key
        (``romexp.data.cache``)."""
        files = expand_paths(self.paths)
        if self.forecast_paths is not None:
            files += expand_paths(self.forecast_paths, key="data.forecast_paths")
        return files

    def _selection(self, forecast: bool = False) -> Selection:
        dates = None
        if self.train_dates is not None and self.test_dates is not None:
            dates = frozenset(str(d) for d in (*self.train_dates, *self.test_dates))
        want = ("u", "v", "w", "t") if self.vertical_wind else ("u", "v")
        return Selection(self.area, self.levels_hpa, self.hours, dates, want if forecast else (*want, "z"))

    def read(self) -> xr.Dataset:
        """All files checked, cut and joined: dims (time, level, latitude, longitude), SI units."""
        ds = read_all(self.paths, self._selection())
        names = self._names(ds)
        self._check_extent(ds, names)
        if ds.sizes["time"] < 2:
            if self.steady:
                fail(
                    names,
                    ds.attrs["time_name"],
                    f"data.steady=true: the files hold one time "
                    f"({when(ds['time'].values[0])}), the steady test wind; the flow model needs training "
                    "snapshots at other times: add files of other dates to data.paths",
                )
            fail(
                names,
                ds.attrs["time_name"],
                f"a single time step ({np.datetime_as_string(ds['time'].values[0], unit='m')}); "
                "at least 2 are needed (hourly snapshots over several days), or set data.steady=true to hold it",
            )
        return ds

    def read_forecast(self, truth: xr.Dataset) -> xr.Dataset | None:
        """The forecast files joined and checked against the truth's grid (None without forecast_paths)."""
        if self.forecast_paths is None:
            return None
        fc = read_all(self.forecast_paths, self._selection(forecast=True), key="data.forecast_paths")
        check_forecast_grid(truth, fc)
        return fc.assign_coords(issue=("time", issue_times(fc)))

    @staticmethod
    def _names(ds: xr.Dataset) -> str:
        return ", ".join(map(str, ds.attrs["files"][:3])) + (" ..." if len(ds.attrs["files"]) > 3 else "")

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
            fail(
                names,
                var,
                f"the domain (lat {lat[0]:g} to {lat[-1]:g}, lon {lon[0]:g} to {lon[-1]:g}) is "
                f"{wx:.0f} km x {wy:.0f} km: its half-width {half:.0f} km is not larger than "
                f"scenario.radius_km={self.check_radius_km:g}; enlarge data.area or lower the radius",
            )

    def altitudes(self, ds: xr.Dataset) -> tuple[np.ndarray, str]:
        """Altitude (m) of each level of ``ds`` (read()), and where it came from."""
        p = ds["level"].values
        if "z" in ds:
            alt = ds["z"].mean(("time", "latitude", "longitude")).values / G0
            src = "geopotential"
            if np.any(np.diff(alt) <= 0):
                fail(
                    ", ".join(ds.attrs["files"][:3]),
                    "z",
                    f"mean geopotential height "
                    f"{np.round(alt).tolist()} m does not increase as pressure decreases "
                    f"({np.round(p / 100, 3).tolist()} hPa)",
                )
        else:
            alt = standard_atmosphere_altitude(p)
            src = "standard_atmosphere"
        return alt, src

    def _components(self, ds: xr.Dataset) -> list[str]:
        comps = ["u", "v"]
        if not self.vertical_wind:
            log.info("ERA5: vertical wind not used (data.vertical_wind=false): w and t not read")
        elif "w" not in ds:
            log.info("ERA5: no vertical velocity in the files; the model uses u and v only")
        elif "t" not in ds:
            log.info(
                "ERA5: vertical velocity w (Pa/s) dropped: temperature t is needed to convert it "
                "to m/s (w = -omega R_d T / (p g)); the model uses u and v only"
            )
        else:
            comps.append("w")
        return comps

    def spans(self, ds: xr.Dataset, names: str) -> dict[str, tuple[np.ndarray, str]]:
        """Time indices of ``ds`` of the train and test spans, and a label of each (its dates)."""
        dates = np.unique(ds["time"].values.astype("datetime64[D]"))
        train, test = self._split(dates, names)
        day = ds["time"].values.astype("datetime64[D]")
        return {
            k: (np.flatnonzero(np.isin(day, d)), ",".join(str(x) for x in d))
            for k, d in (("train", train), ("test", test))
        }

    def load(self) -> FlowData:
        ds = self.read()
        names = self._names(ds)
        fc = self.read_forecast(ds)
        alt, alt_src = self.altitudes(ds)
        if self.check_altitudes_km is not None:
            lo, hi = alt[0] / 1e3, alt[-1] / 1e3
            for key, a in altitude_checks(self.check_altitudes_km):
                if a is not None and not lo - 1e-6 <= float(a) <= hi + 1e-6:
                    levels = np.round(ds["level"].values / 100, 3).tolist()
                    err = ERA5Error(
                        f"{key or 'the scenario altitude'}={float(a):g}: outside the data's altitudes, "
                        f"{lo:.2f} to {hi:.2f} km (levels {levels} hPa, {alt_src.replace('_', ' ')}; {names}): "
                        f"set {key or 'the scenario altitudes'} inside them or add levels (data.levels_hpa)"
                    )
                    err.hint = (  # type: ignore[attr-defined]
                        "romexp --cfg job shows the scenario.* altitudes; a preset sets them for its data "
                        "(e.g. experiment=strato_48h)"
                    )
                    raise err
        comps = self._components(ds)
        t_all = ds["time"].values
        dt = float(np.median(np.diff(t_all).astype("timedelta64[s]").astype(float)))
        geo = self._geometry(ds, alt)
        spans = {}
        for key, (idx, label) in self.spans(ds, names).items():
            if key == "test" and self.steady:
                idx = idx[:1]
            elif idx.size < 2:
                fail(names, "time", f"the {key} span ({label}) has {idx.size} time step(s); at least 2 are needed")
            sub = ds.isel(time=idx)
            f = None if fc is None else forecast_for(fc, sub["time"].values, tuple(comps), key)
            spans[key] = self._contract(
                sub,
                f,
                comps,
                geo,
                dt,
                alt_src,
                label,
                steady_h=self.check_duration_h if key == "test" and self.steady else None,
            )
            validate_dataset(spans[key], f"ERA5 {key} span ({names})")
        self._log_summary(ds, spans, comps, dt, alt_src, names, geo)
        return FlowData(train=spans["train"], test=spans["test"])

    def _log_summary(self, ds, spans, comps, dt, alt_src, names, geo) -> None:
        segs_test = int(spans["test"]["segment"].values.max()) + 1
        if segs_test > 1:
            log.warning(
                "ERA5: the test span (%s) has %d separate pieces; the closed loop runs from its start "
                "and interpolates the truth across the gaps: choose contiguous test dates",
                spans["test"].attrs["dates"],
                segs_test,
            )
        if self.check_duration_h is not None:
            span_h = float(spans["test"]["time"].values[-1]) / 3600.0
            if span_h + 1e-6 < float(self.check_duration_h):
                short = span_h + dt / 3600.0 + 1e-6 < float(self.check_duration_h)
                log.log(
                    logging.WARNING if short else logging.INFO,
                    "ERA5: the test span covers %.1f h, less than "
                    "scenario.duration_h=%g: the truth is held at its last snapshot for the rest",
                    span_h,
                    float(self.check_duration_h),
                )
        lat, lon = geo["lat"], geo["lon"]
        log.info(
            "ERA5: %d file(s), %d x %d x %d grid (lat x lon x levels %s hPa), train %s / %d snapshots in %d "
            "segment(s), test %s, w %s, altitude from %s, forecast %s%s",
            len(ds.attrs["files"]),
            lat.size,
            lon.size,
            geo["alt"].size,
            np.round(ds["level"].values / 100, 3).tolist(),
            spans["train"].attrs["dates"],
            spans["train"].sizes["time"],
            int(spans["train"]["segment"].values.max()) + 1,
            spans["test"].attrs["dates"],
            "kept" if "w" in comps else "dropped",
            alt_src.replace("_", " "),
            "paired" if "forecast_u" in spans["test"] else "none",
            ", steady test wind" if self.steady else "",
        )

    def _split(self, dates: np.ndarray, names: str) -> tuple[np.ndarray, np.ndarray]:
        dates = np.asarray(dates, dtype="datetime64[D]")
        req_train = None if self.train_dates is None else np.array(sorted(self.train_dates), dtype="datetime64[D]")
        req_test = None if self.test_dates is None else np.array(sorted(self.test_dates), dtype="datetime64[D]")
        for key, req in (("train_dates", req_train), ("test_dates", req_test)):
            if req is not None:
                missing = req[~np.isin(req, dates)]
                if missing.size:
                    fail(
                        names,
                        "time",
                        f"data.{key} {[str(d) for d in missing]} not in the files (they hold "
                        f"{[str(d) for d in dates]})",
                    )
        if req_test is not None:
            test = req_test
        else:
            rest = dates if req_train is None else dates[~np.isin(dates, req_train)]
            if not rest.size:
                fail(names, "time", "no date left for the test span; set data.test_dates")
            test = rest[-1:]
        train = req_train if req_train is not None else dates[~np.isin(dates, test)]
        if train.size == 0:
            if self.steady:  # one date: its first snapshot is the steady test wind, the rest trains
                return dates, dates
            fail(
                names,
                "time",
                f"the files hold only {[str(d) for d in dates]}, all used for testing; "
                "give at least two dates (train and test)",
            )
        return train, test

    @staticmethod
    def _geometry(ds: xr.Dataset, alt: np.ndarray) -> dict:
        lat, lon = ds["latitude"].values, ds["longitude"].values
        lat0, lon0 = float((lat[0] + lat[-1]) / 2), float((lon[0] + lon[-1]) / 2)
        x, _ = project(lat0, lon, lat0, lon0)
        _, y = project(lat, lon0, lat0, lon0)
        return {
            "lat": lat,
            "lon": lon,
            "lat0": lat0,
            "lon0": lon0,
            "x": x,
            "y": y,
            "alt": alt,
            "vol": cell_volumes(lat, lon, alt),
        }

    def _contract(self, ds, fc, comps, geo, dt, alt_src, label, steady_h=None) -> xr.Dataset:
        t = ds["time"].values
        t0 = t[0]
        ts = _seconds(t, t0)
        brk = np.diff(ts) > 1.5 * dt
        if self.segment_by_file:
            brk |= np.diff(ds["file_id"].values) != 0
        seg = np.concatenate([[0], np.cumsum(brk)]).astype("int64")
        p = ds["level"].values
        long = {"u": "eastward wind", "v": "northward wind", "w": "upward wind"}
        fields = {c: (omega_to_w(ds["w"].values, ds["t"].values, p) if c == "w" else ds[c].values) for c in comps}
        if fc is not None:
            fields.update({f"forecast_{c}": fc[c] for c in comps})
        if steady_h is not None:  # the first snapshot held over the span
            ts = np.arange(0.0, float(steady_h) * 3600.0 + 0.5 * dt, dt)
            if ts[-1] < float(steady_h) * 3600.0 - 1e-6:
                ts = np.append(ts, float(steady_h) * 3600.0)
            seg = np.zeros(ts.size, "int64")
            fields = {k: np.repeat(np.asarray(a)[:1], ts.size, axis=0) for k, a in fields.items()}
        data: dict[str, tuple[tuple[str, ...], Any, dict[str, str]]] = {}
        for k, a in fields.items():
            c = k.rsplit("_", 1)[-1]
            name = long[c] if k == c else f"forecast of the {long[c]}"
            data[k] = (("time", "z", "y", "x"), np.asarray(a, float), {"units": "m s-1", "long_name": name})
        data["cell_volume"] = (
            ("z", "y", "x"),
            geo["vol"],
            {"units": "m3", "long_name": "true cell volume R^2 cos(lat) dlambda dphi dz (trapezoid widths)"},
        )
        nu = self.eddy_viscosity_m2ps
        lat0, lon0 = geo["lat0"], geo["lon0"]
        attrs = {
            "t0": np.datetime_as_string(t0, unit="s"),
            "source": "era5",
            "lat0": lat0,
            "lon0": lon0,
            "projection": (
                f"local equirectangular about lat0={lat0:g}, lon0={lon0:g} degrees: "
                f"x = R cos(lat0) (lon - lon0) pi/180, y = R (lat - lat0) pi/180, R = {R_EARTH:g} m"
            ),
            "altitude_source": alt_src,
            "dates": label,
            "files": ",".join(Path(ds.attrs["files"][i]).name for i in np.unique(ds["file_id"].values)),
            "viscosity_x": nu[0],
            "viscosity_y": nu[1],
            "viscosity_z": nu[2],
        }
        coords: dict[str, tuple[Any, ...]] = {
            "time": ("time", ts, {"units": "s", "long_name": f"seconds since {attrs['t0']}"}),
            "segment": ("time", seg),
            "z": ("z", np.asarray(geo["alt"], float), {"units": "m", "long_name": "altitude (geopotential height)"}),
            "y": ("y", np.asarray(geo["y"], float), {"units": "m", "long_name": "northward distance from lat0"}),
            "x": ("x", np.asarray(geo["x"], float), {"units": "m", "long_name": "eastward distance from lon0"}),
            "lat": ("y", np.asarray(geo["lat"], float), {"units": "degrees_north"}),
            "lon": ("x", np.asarray(geo["lon"], float), {"units": "degrees_east"}),
            "pressure": ("z", np.asarray(p, float), {"units": "Pa"}),
        }
        if steady_h is not None:
            attrs["steady"] = 1
            coords["time"][2]["long_name"] += " (steady: the snapshot at t0 held)"
        if fc is not None:
            issue = _seconds(fc["issue"], t0)
            if steady_h is not None:
                issue = np.full(ts.size, issue[0])
            if np.unique(issue).size == 1:
                attrs["forecast_issue_time"] = float(issue[0])
            else:
                coords["forecast_issue"] = (
                    "time",
                    issue,
                    {"units": "s", "long_name": f"forecast issue time, seconds since {attrs['t0']}"},
                )
        return xr.Dataset(data, coords=coords, attrs=attrs)
