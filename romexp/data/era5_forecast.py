"""Pairing a forecast with the truth: same grid, same valid times, issue time per time.

The forecast files (``data.forecast_paths``) are read like the truth's (``romexp.data.era5_read``)
and joined along valid time. For each span the forecast must hold every valid time of the
truth span (no interpolation in time: the forecast is sampled where the truth is) on the same
pressure levels, latitudes and longitudes; otherwise one ``ERA5Error`` names the file and what
differs. Issue time of each forecast file: the one recorded in the file (``read_file``), else
its first valid time (an analysis-initialised forecast, logged once).
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from romexp.data.era5_geometry import omega_to_w
from romexp.data.era5_read import fail, log, when


def check_forecast_grid(truth: xr.Dataset, fc: xr.Dataset) -> None:
    """Refuse a forecast whose levels, latitudes or longitudes are not the truth's."""
    for c, unit, show in (
        ("level", " hPa", lambda v: np.round(v / 100, 3).tolist()),
        ("latitude", "", lambda v: np.round(v, 4).tolist()),
        ("longitude", "", lambda v: np.round(v, 4).tolist()),
    ):
        a, b = truth[c].values, fc[c].values
        if a.shape != b.shape or not np.allclose(a, b, rtol=0, atol=1e-6 * max(1.0, np.abs(a).max())):
            fail(
                fc.attrs["files"][0],
                c,
                f"forecast on another grid: {c} {show(b)}{unit} vs the truth's "
                f"{show(a)}{unit} ({truth.attrs['files'][0]}); give the forecast on the "
                "truth's grid (or cut both alike with data.area / data.levels_hpa)",
            )


def issue_times(fc: xr.Dataset) -> np.ndarray:
    """Issue time (datetime64[s]) of each forecast snapshot: its file's issue time, else the file's first time."""
    t = fc["time"].values.astype("datetime64[s]")
    fid = np.asarray(fc["file_id"].values)
    out = np.empty(t.size, "datetime64[s]")
    guessed = []
    for i, (path, issue) in enumerate(zip(fc.attrs["files"], fc.attrs["issue_times"])):
        sel = fid == i
        if not sel.any():
            continue
        if issue is None:
            issue = t[sel].min()
            guessed.append(path)
        out[sel] = np.datetime64(issue, "s")
    if guessed:
        log.info(
            "ERA5 forecast: %d file(s) record no issue time (e.g. %s); their first valid time is taken "
            "as the issue time",
            len(guessed),
            guessed[0],
        )
    return out


def forecast_for(fc: xr.Dataset, times: np.ndarray, comps: tuple[str, ...], span: str) -> dict:
    """The forecast at the truth's valid ``times`` (datetime64): arrays (time, level, lat, lon)
    in m/s per component of ``comps`` and ``issue`` (datetime64[s]) per time."""
    ft = fc["time"].values
    idx = np.searchsorted(ft, times)
    ok = (idx < ft.size) & (ft[np.minimum(idx, ft.size - 1)] == times)
    if not ok.all():
        first = times[~ok][0]
        fail(
            ", ".join(fc.attrs["files"][:2]) + (" ..." if len(fc.attrs["files"]) > 2 else ""),
            "time",
            f"forecast does not cover {when(first)} of the {span} span ({int((~ok).sum())} valid time(s) missing; "
            f"the forecast files cover {when(ft[0])} to {when(ft[-1])}): give data.forecast_paths for every "
            "time of data.paths",
        )
    sub = fc.isel(time=idx)
    out = {}
    for c in comps:
        if c == "w":
            if "w" not in sub or "t" not in sub:
                fail(
                    fc.attrs["files"][0],
                    "w",
                    "missing from the forecast (w and t are needed) while the truth's "
                    "vertical wind is used: add them or set data.vertical_wind=false",
                )
            out["w"] = omega_to_w(sub["w"].values, sub["t"].values, sub["level"].values)
        else:
            out[c] = np.asarray(sub[c].values, float)
    out["issue"] = (fc["issue"].values if "issue" in fc.coords else issue_times(fc))[idx]
    return out
