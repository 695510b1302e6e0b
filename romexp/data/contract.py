"""The one dataset contract every flow source delivers, and its validator.

A flow dataset is an ``xarray.Dataset`` with
- data variables ``u``, ``v`` (required) and ``w`` (optional), m/s, dims ``(time, z, y, x)``;
- 1-D coordinates ``time`` (s since ``attrs['t0']``), ``z``, ``y``, ``x`` (m), strictly increasing;
- optional coordinate ``segment`` on ``time``: integer id of the contiguous piece each
  snapshot belongs to (absent means one segment). Time derivatives never cross segments.
- optional data variables ``force_u``, ``force_v``, ``force_w`` (m s-2, dims (z, y, x)): a
  steady body force, used by the Galerkin projection when present;
- optional data variable ``cell_volume`` (m3, dims (z, y, x)): quadrature weights of the
  grid; computed from the coordinates when absent;
- optional attributes ``periodic`` (space-separated axis names, e.g. ``"x y z"``),
  ``viscosity_x``, ``viscosity_y``, ``viscosity_z`` (m2 s-1) and
  ``inner_product_weights`` (one weight per velocity component, see ``romexp.data.grid``).
- optional forecast of the same wind on the same grid and times: data variables
  ``forecast_u``, ``forecast_v`` (together) and ``forecast_w`` (optional), m/s, dims
  ``(time, z, y, x)``; attribute ``forecast_issue_time`` (s, origin of ``time``) and/or, for
  spans that join several forecasts, a coordinate ``forecast_issue`` (s) on ``time``: the
  issue time of the forecast valid at each snapshot. Helpers: ``has_forecast``,
  ``forecast_fields``, ``error_dataset`` (the forecast error truth - forecast as a dataset).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import NoReturn

import numpy as np
import xarray as xr

from romexp.conventions import DIMS
from romexp.errors import DatasetError

VELOCITY_UNITS = {"m s-1", "m/s", "m s**-1", "m s^-1"}
FORECAST_PREFIX = "forecast_"
"""A forecast of component ``c`` is the data variable ``forecast_<c>``."""


@dataclass(frozen=True)
class FlowData:
    """Training snapshots and the held-out test span (the truth of the closed loop)."""

    train: xr.Dataset
    test: xr.Dataset

    @property
    def dt_s(self) -> float:
        """Sampling step of the snapshots (s)."""
        return float(np.median(np.diff(self.train["time"].values)))


def _fail(name: str, what: str) -> NoReturn:
    raise DatasetError(f"{name}: {what}")


def _check_layout(da: xr.DataArray, var: str, name: str, fix: str) -> None:
    """A velocity variable has dims ``DIMS`` and m/s units (when it states units)."""
    if tuple(da.dims) != DIMS:
        _fail(name, f"variable '{var}' has dims {tuple(da.dims)}; expected {DIMS}{fix}")
    units = da.attrs.get("units")
    if units is not None and units not in VELOCITY_UNITS:
        _fail(name, f"variable '{var}' has units '{units}'; expected m/s ('m s-1')")


def _check_finite(da: xr.DataArray, var: str, name: str, fix: str) -> None:
    bad = int(np.count_nonzero(~np.isfinite(da.values)))
    if bad:
        _fail(name, f"variable '{var}' has {bad} NaN or infinite values; {fix}")


def validate_dataset(ds: xr.Dataset, name: str = "dataset", min_times: int = 2) -> xr.Dataset:
    """Check ``ds`` against the contract and return it; raise ``DatasetError`` naming the problem."""
    if not isinstance(ds, xr.Dataset):
        _fail(name, f"expected an xarray.Dataset, got {type(ds).__name__}")
    for var in ("u", "v"):
        if var not in ds.data_vars:
            _fail(
                name,
                f"variable '{var}' is missing (have {sorted(map(str, ds.data_vars))}); "
                "u and v are required, w is optional",
            )
    for var in ("u", "v", "w"):
        if var not in ds.data_vars:
            continue
        _check_layout(ds[var], var, name, " (transpose with ds.transpose('time', 'z', 'y', 'x'))")
    for dim in DIMS:
        if dim not in ds.coords:
            _fail(name, f"coordinate '{dim}' is missing; coordinates must be given in m and s")
        c = np.asarray(ds[dim].values)
        if c.ndim != 1:
            _fail(name, f"coordinate '{dim}' must be 1-D")
        if not np.issubdtype(c.dtype, np.number):
            _fail(
                name,
                f"coordinate '{dim}' has dtype {c.dtype}; expected numbers "
                f"({'seconds' if dim == 'time' else 'metres'})",
            )
        if not np.all(np.isfinite(c)):
            _fail(name, f"coordinate '{dim}' has non-finite values")
        if c.size > 1 and not np.all(np.diff(c) > 0):
            _fail(
                name, f"coordinate '{dim}' is not strictly increasing; sort it (ds.sortby('{dim}')) and drop duplicates"
            )
    for dim in ("x", "y", "z"):
        if ds.sizes[dim] < 2:
            _fail(name, f"dimension '{dim}' has {ds.sizes[dim]} point(s); at least 2 are needed")
    if ds.sizes["time"] < min_times:
        _fail(name, f"has {ds.sizes['time']} time step(s); at least {min_times} are needed")
    for var in ("u", "v", "w"):
        if var in ds.data_vars:
            _check_finite(ds[var], var, name, "fill or crop them before use")
    if "segment" in ds.coords and ds["segment"].dims != ("time",):
        _fail(name, "coordinate 'segment' must lie along 'time'")
    _validate_forecast(ds, name)
    return ds


def _validate_forecast(ds: xr.Dataset, name: str) -> None:
    """The optional forecast variables obey the same rules as u, v, w (module docstring)."""
    if "forecast_issue" in ds.coords:
        fi = ds["forecast_issue"]
        if fi.dims != ("time",) or not np.issubdtype(fi.dtype, np.number) or not np.all(np.isfinite(fi.values)):
            _fail(name, "coordinate 'forecast_issue' must lie along 'time' and hold finite seconds")
    present = [c for c in ("u", "v", "w") if FORECAST_PREFIX + c in ds.data_vars]
    if not present:
        return
    for c in ("u", "v"):
        if c not in present:
            _fail(
                name,
                f"variable 'forecast_{c}' is missing (have {sorted(map(str, ds.data_vars))}); a forecast "
                "needs forecast_u and forecast_v (forecast_w optional)",
            )
    if "forecast_w" in ds.data_vars and "w" not in ds.data_vars:
        _fail(name, "variable 'forecast_w' is present but 'w' is not; drop forecast_w or add w")
    for c in present:
        var = FORECAST_PREFIX + c
        _check_layout(
            ds[var],
            var,
            name,
            ", the same grid and times as the truth (pair the forecast with the truth by time first)",
        )
        _check_finite(ds[var], var, name, "the forecast must cover every grid point and time of the truth")
    issue = ds.attrs.get("forecast_issue_time")
    if issue is not None:
        try:
            ok = bool(np.all(np.isfinite(np.asarray(issue, dtype=float))))
        except (TypeError, ValueError):
            ok = False
        if not ok:
            _fail(name, f"attribute 'forecast_issue_time'={issue!r}; expected seconds (a finite number)")


def has_forecast(ds: xr.Dataset) -> bool:
    """Whether ``ds`` carries a forecast (``forecast_u`` and ``forecast_v``)."""
    return all(FORECAST_PREFIX + c in ds.data_vars for c in ("u", "v"))


def require_forecast(ds: xr.Dataset, name: str, why: str) -> None:
    """Raise ``DatasetError`` (one line naming ``name`` and ``why``) unless ``ds`` has a forecast."""
    if not has_forecast(ds):
        _fail(name, f"has no forecast (variables forecast_u, forecast_v; have {sorted(map(str, ds.data_vars))}); {why}")


def forecast_fields(ds: xr.Dataset, components: tuple[str, ...] | None = None) -> np.ndarray:
    """The forecast as one array (time, component, z, y, x), float64, m/s."""
    comps = components or forecast_components(ds)
    missing = [FORECAST_PREFIX + c for c in comps if FORECAST_PREFIX + c not in ds.data_vars]
    if missing:
        _fail("dataset", f"forecast variable(s) {missing} missing (have {sorted(map(str, ds.data_vars))})")
    return np.stack([np.asarray(ds[FORECAST_PREFIX + c].values, dtype=float) for c in comps], axis=1)


def forecast_components(ds: xr.Dataset) -> tuple[str, ...]:
    """The velocity components that have both truth and forecast, in the conventional order."""
    return tuple(c for c in velocity_components(ds) if FORECAST_PREFIX + c in ds.data_vars)


def error_dataset(ds: xr.Dataset) -> xr.Dataset:
    """The forecast error e = truth - forecast as a contract dataset.

    ``u := u - forecast_u`` (likewise v and w; a truth component without a forecast is dropped),
    the forecast variables removed, same coordinates and attributes. The ``segment``
    coordinate is refined so that a segment never spans two forecasts (``forecast_issue``):
    the error restarts at every issue, so no time derivative or snapshot pair may cross one.
    """
    require_forecast(ds, "dataset", "error_dataset needs the forecast paired with the truth")
    comps = forecast_components(ds)
    out = ds.drop_vars(
        [v for v in ds.data_vars if str(v).startswith(FORECAST_PREFIX)]
        + [c for c in velocity_components(ds) if c not in comps]
    )
    for c in comps:
        out[c] = ds[c] - ds[FORECAST_PREFIX + c]
        out[c].attrs = dict(ds[c].attrs)
    if "forecast_issue" in ds.coords:
        n = ds.sizes["time"]
        ids = _seg_ids(ds)
        issue = np.asarray(ds["forecast_issue"].values, dtype=float)
        new = np.zeros(n, dtype=np.int64)
        new[1:] = np.cumsum((ids[1:] != ids[:-1]) | (issue[1:] != issue[:-1]))
        out = out.assign_coords(segment=("time", new))
    out.attrs = dict(ds.attrs)
    out.attrs["forecast_error"] = 1
    return out


def _seg_ids(ds: xr.Dataset) -> np.ndarray:
    ids = np.zeros(ds.sizes["time"], dtype=np.int64)
    for i, s in enumerate(segments(ds)):
        ids[s] = i
    return ids


def segments(ds: xr.Dataset) -> list[slice]:
    """Index slices along ``time`` of the contiguous segments of ``ds``.

    Uses the ``segment`` coordinate when present; otherwise a gap larger than 1.5 times
    the median step starts a new segment.
    """
    n = ds.sizes["time"]
    if "segment" in ds.coords:
        ids = np.asarray(ds["segment"].values)
        cuts = np.flatnonzero(ids[1:] != ids[:-1]) + 1
    else:
        t = np.asarray(ds["time"].values, dtype=float)
        if n < 2:
            return [slice(0, n)]
        dt = np.diff(t)
        cuts = np.flatnonzero(dt > 1.5 * np.median(dt)) + 1
    edges = [0, *cuts.tolist(), n]
    return [slice(a, b) for a, b in itertools.pairwise(edges) if b > a]


def velocity_components(ds: xr.Dataset) -> tuple[str, ...]:
    """The velocity components the dataset holds, in the conventional order."""
    return tuple(c for c in ("u", "v", "w") if c in ds.data_vars)


def stack_velocity(ds: xr.Dataset, components: tuple[str, ...] | None = None) -> np.ndarray:
    """Velocity as one array of shape (time, component, z, y, x), float64."""
    comps = components or velocity_components(ds)
    return np.stack([np.asarray(ds[c].values, dtype=float) for c in comps], axis=1)
