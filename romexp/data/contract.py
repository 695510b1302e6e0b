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
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
import xarray as xr

from romexp.conventions import DIMS

VELOCITY_UNITS = {"m s-1", "m/s", "m s**-1", "m s^-1"}


class DatasetError(ValueError):
    """A flow dataset breaks the contract; the message names the dataset, field and fix."""


@dataclass(frozen=True)
class FlowData:
    """Training snapshots and the held-out test span (the truth of the closed loop)."""

    train: xr.Dataset
    test: xr.Dataset

    @property
    def dt_s(self) -> float:
        """Sampling step of the snapshots (s)."""
        return float(np.median(np.diff(self.train["time"].values)))


@runtime_checkable
class FlowSource(Protocol):
    """Anything that delivers a ``FlowData`` obeying the contract."""

    def load(self) -> FlowData: ...


def _fail(name: str, what: str) -> None:
    raise DatasetError(f"{name}: {what}")


def validate_dataset(ds: xr.Dataset, name: str = "dataset", min_times: int = 2) -> xr.Dataset:
    """Check ``ds`` against the contract and return it; raise ``DatasetError`` naming the problem."""
    if not isinstance(ds, xr.Dataset):
        _fail(name, f"expected an xarray.Dataset, got {type(ds).__name__}")
    for var in ("u", "v"):
        if var not in ds.data_vars:
            _fail(name, f"variable '{var}' is missing (have {sorted(ds.data_vars)}); "
                        "u and v are required, w is optional")
    for var in ("u", "v", "w"):
        if var not in ds.data_vars:
            continue
        da = ds[var]
        if tuple(da.dims) != DIMS:
            _fail(name, f"variable '{var}' has dims {tuple(da.dims)}; expected {DIMS} "
                        "(transpose with ds.transpose('time', 'z', 'y', 'x'))")
        units = da.attrs.get("units")
        if units is not None and units not in VELOCITY_UNITS:
            _fail(name, f"variable '{var}' has units '{units}'; expected m/s ('m s-1')")
    for dim in DIMS:
        if dim not in ds.coords:
            _fail(name, f"coordinate '{dim}' is missing; coordinates must be given in m and s")
        c = np.asarray(ds[dim].values)
        if c.ndim != 1:
            _fail(name, f"coordinate '{dim}' must be 1-D")
        if not np.issubdtype(c.dtype, np.number):
            _fail(name, f"coordinate '{dim}' has dtype {c.dtype}; expected numbers "
                        f"({'seconds' if dim == 'time' else 'metres'})")
        if not np.all(np.isfinite(c)):
            _fail(name, f"coordinate '{dim}' has non-finite values")
        if c.size > 1 and not np.all(np.diff(c) > 0):
            _fail(name, f"coordinate '{dim}' is not strictly increasing; sort it "
                        f"(ds.sortby('{dim}')) and drop duplicates")
    for dim in ("x", "y", "z"):
        if ds.sizes[dim] < 2:
            _fail(name, f"dimension '{dim}' has {ds.sizes[dim]} point(s); at least 2 are needed")
    if ds.sizes["time"] < min_times:
        _fail(name, f"has {ds.sizes['time']} time step(s); at least {min_times} are needed")
    for var in ("u", "v", "w"):
        if var in ds.data_vars:
            bad = int(np.count_nonzero(~np.isfinite(ds[var].values)))
            if bad:
                _fail(name, f"variable '{var}' has {bad} NaN or infinite values; "
                            "fill or crop them before use")
    if "segment" in ds.coords and ds["segment"].dims != ("time",):
        _fail(name, "coordinate 'segment' must lie along 'time'")
    return ds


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
    return [slice(a, b) for a, b in zip(edges[:-1], edges[1:]) if b > a]


def velocity_components(ds: xr.Dataset) -> tuple[str, ...]:
    """The velocity components the dataset holds, in the conventional order."""
    return tuple(c for c in ("u", "v", "w") if c in ds.data_vars)


def stack_velocity(ds: xr.Dataset, components: tuple[str, ...] | None = None) -> np.ndarray:
    """Velocity as one array of shape (time, component, z, y, x), float64."""
    comps = components or velocity_components(ds)
    return np.stack([np.asarray(ds[c].values, dtype=float) for c in comps], axis=1)
