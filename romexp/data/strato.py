"""The realistic stratospheric set (``${paths.data_dir}/strato``, docs/paths.md): episodes of forecast/truth pairs.

Each episode is a pair of files in the ERA5 current layout, ``truth_YYYYMMDD.nc`` (the wind that
blows) and ``forecast_YYYYMMDD.nc`` (the forecast an operator has at the episode's start), 48
hourly valid times from 00 UTC of the date; episodes are independent draws (README of the set).
``StratoSource`` reads them with the ERA5 reader (``romexp.data.era5.ERA5Source``): truth files
as ``paths``, forecast files as ``forecast_paths``, so every span carries ``forecast_u`` /
``forecast_v`` paired by valid time.

Split: ``train_episodes`` (list of dates 'YYYY-MM-DD' or 0-based indices in date order; default
the first 10) are the training span, one ``segment`` per episode (never joined across episodes,
even if two touched); ``test_episode`` (a date or an index, default 10) is the test span, one
whole episode, time 0 at its 00 UTC (``attrs['t0']``). Training time is seconds since the first
training episode's start; each time's forecast issue time is the per-time coordinate
``forecast_issue`` (s, same origin), the test span's the attribute ``forecast_issue_time`` (0).

``error_scale`` (default 1, the archived set): a sensitivity knob on forecast quality, the truth
replaced by forecast + error_scale (truth - forecast) in every span, so the error keeps its
correlations in space, altitude and time and scales in amplitude (2: an error of about 2 m/s rms).

Directory: ``dir`` (the config's ``data.dir``: ``$ROMEXP_STRATO_DIR``, else
``${paths.data_dir}/strato``), else ``$ROMEXP_STRATO_DIR``, else ``strato`` in the user data
directory (``romexp.paths.data_dir()``: ``$ROMEXP_DATA_DIR``, else ``~/.local/share/romexp``);
the same wherever romexp is installed or started from.
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import xarray as xr

from romexp.data.contract import FORECAST_PREFIX, FlowData
from romexp.data.era5 import DEFAULT_EDDY_VISCOSITY, ERA5Source
from romexp.errors import ERA5Error, StratoError
from romexp.paths import data_dir

ENV_DIR = "ROMEXP_STRATO_DIR"


DEFAULT_TRAIN = 10
_NAME = re.compile(r"^truth_(\d{8})\.nc$")


def strato_dir(dir: str | os.PathLike | None = None) -> Path:
    """The data directory: ``dir``, else $ROMEXP_STRATO_DIR, else ``strato`` in the user data directory."""
    if dir not in (None, ""):
        return Path(os.path.expanduser(str(dir))).resolve()
    if os.environ.get(ENV_DIR):
        return Path(os.path.expanduser(os.environ[ENV_DIR])).resolve()
    return (Path(data_dir()) / "strato").resolve()


def episodes(folder: Path) -> list[tuple[str, Path, Path]]:
    """(date 'YYYY-MM-DD', truth file, forecast file) of every episode in ``folder``, by date."""
    out = []
    for p in sorted(folder.iterdir()):
        m = _NAME.match(p.name)
        if m:
            d = m.group(1)
            fc = folder / f"forecast_{d}.nc"
            if not fc.is_file():
                raise StratoError(
                    f"{p}: episode {d} has no forecast file {fc.name} beside it; every truth_YYYYMMDD.nc "
                    "needs its forecast_YYYYMMDD.nc"
                )
            out.append((f"{d[:4]}-{d[4:6]}-{d[6:]}", p, fc))
    if not out:
        raise StratoError(
            f"data.dir: {folder} holds no truth_YYYYMMDD.nc file; point data.dir (or ${ENV_DIR}) at the strato data set"
        )
    return out


def scale_error(ds: xr.Dataset, scale: float) -> xr.Dataset:
    """``ds`` with every wind component c that has a forecast replaced by f_c + scale (c - f_c)."""
    out = ds.copy()
    for c in ("u", "v", "w"):
        f = FORECAST_PREFIX + c
        if c in ds and f in ds:
            out[c] = (ds[f] + scale * (ds[c] - ds[f])).assign_attrs(ds[c].attrs)
    out.attrs["error_scale"] = float(scale)
    return out


def _pick(spec, dates: list[str], key: str) -> int:
    """Index of an episode given as an index or a date ('YYYY-MM-DD' or 'YYYYMMDD')."""
    if isinstance(spec, (int, np.integer)) and not isinstance(spec, bool):
        if not 0 <= int(spec) < len(dates):
            raise StratoError(
                f"data.{key}={spec}: episode index out of range 0..{len(dates) - 1} "
                f"({len(dates)} episodes, {dates[0]} to {dates[-1]})"
            )
        return int(spec)
    s = str(spec).strip()
    if s.isdigit() and len(s) == 8:
        s = f"{s[:4]}-{s[4:6]}-{s[6:]}"
    elif s.isdigit():
        return _pick(int(s), dates, key)
    if s not in dates:
        raise StratoError(f"data.{key}={spec!r}: no episode of that date; the episodes start on {', '.join(dates)}")
    return dates.index(s)


class StratoSource(ERA5Source):
    """Episodes of the strato set as contract datasets with the paired forecast (module doc).

    dir: the data directory (None: $ROMEXP_STRATO_DIR, else strato in the user data directory).
    train_episodes: dates or indices of the training episodes (None: the first 10, less the test one).
    test_episode: date or index of the test episode (default 10, the first after the default training set).
    error_scale: truth := forecast + error_scale (truth - forecast) (module docstring; 1 = as archived).
    The other keys are ERA5Source's (area, levels_hpa, hours, eddy viscosity, vertical wind, checks).
    """

    segment_by_file = True

    def __init__(
        self,
        dir: str | None = None,
        train_episodes: Sequence | None = None,
        test_episode=DEFAULT_TRAIN,
        area: Sequence[float] | None = None,
        levels_hpa: Sequence[float] | None = None,
        hours: Sequence[int] | None = None,
        eddy_viscosity_m2ps: Sequence[float] = DEFAULT_EDDY_VISCOSITY,
        vertical_wind: bool = True,
        check_radius_km: float | None = None,
        check_altitudes_km: Mapping[str, float | None] | Sequence[float | None] | None = None,
        check_duration_h: float | None = None,
        error_scale: float = 1.0,
    ):
        if isinstance(error_scale, bool) or not (
            isinstance(error_scale, (int, float)) and np.isfinite(error_scale) and error_scale >= 0
        ):
            raise StratoError(f"data.error_scale={error_scale!r}: must be a number >= 0 (1 = the archived truth)")
        self.error_scale = float(error_scale)
        super().__init__(
            paths=None,
            area=area,
            levels_hpa=levels_hpa,
            hours=hours,
            eddy_viscosity_m2ps=eddy_viscosity_m2ps,
            vertical_wind=vertical_wind,
            check_radius_km=check_radius_km,
            check_altitudes_km=check_altitudes_km,
            check_duration_h=check_duration_h,
        )
        if isinstance(train_episodes, (str, int)):
            train_episodes = [train_episodes]
        if train_episodes is not None and not len(train_episodes):
            raise StratoError("data.train_episodes: empty; give at least one episode (a date or an index), or null")
        if isinstance(test_episode, bool) or not isinstance(test_episode, (str, int, np.integer)):
            raise StratoError(
                f"data.test_episode={test_episode!r}: expected one episode, a date 'YYYY-MM-DD' or an index"
            )
        self.dir = dir
        self.train_episodes = None if train_episodes is None else list(train_episodes)
        self.test_episode = test_episode

    def select(self) -> tuple[list[str], str]:
        """Find the episodes in the directory and pick the split: (training dates, test date).

        Sets ``dir_``, ``train_episodes_``, ``test_episode_`` and the truth / forecast files read."""
        folder = strato_dir(self.dir)
        if not folder.is_dir():
            how = (
                "data.dir"
                if self.dir not in (None, "")
                else (f"${ENV_DIR}" if os.environ.get(ENV_DIR) else "the user data directory's strato")
            )
            raise StratoError(
                f"data.dir: {folder} ({how}) is not a directory; set data.dir=/path/to/strato "
                f"(or the environment variable {ENV_DIR}, or put the set in paths.data_dir/strato)"
            )
        eps = episodes(folder)
        dates = [e[0] for e in eps]
        test = _pick(self.test_episode, dates, "test_episode")
        if self.train_episodes is None:
            train = [i for i in range(min(DEFAULT_TRAIN, len(dates))) if i != test]
        else:
            train = sorted({_pick(s, dates, "train_episodes") for s in self.train_episodes})
        if test in train:
            raise StratoError(
                f"data.test_episode={self.test_episode!r} ({dates[test]}) is also a training episode "
                f"(data.train_episodes); choose another test episode or leave it out of training"
            )
        if not train:
            raise StratoError("data.train_episodes: no training episode left; give at least one")
        self.dir_ = str(folder)
        self.train_episodes_, self.test_episode_ = [dates[i] for i in train], dates[test]
        self._episode_of = {str(eps[i][1]): dates[i] for i in (*train, test)}
        self.paths = [str(eps[i][1]) for i in (*train, test)]
        self.forecast_paths = [str(eps[i][2]) for i in (*train, test)]
        return self.train_episodes_, self.test_episode_

    def cache_inputs(self) -> list[Path]:
        """The truth and forecast files of the chosen episodes (``select``), for the data cache."""
        self.select()
        return [Path(p) for p in (*self.paths, *(self.forecast_paths or []))]

    def load(self):
        self.select()
        try:
            data = super().load()
        except StratoError:
            raise
        except ERA5Error as exc:  # the ERA5 reader's error, with the strato hint unless it has its own
            err = StratoError(str(exc))
            err.hint = getattr(exc, "hint", None) or StratoError.hint
            raise err from exc
        if self.error_scale == 1.0:
            return data
        return FlowData(scale_error(data.train, self.error_scale), scale_error(data.test, self.error_scale))

    def spans(self, ds: xr.Dataset, names: str) -> dict[str, tuple[np.ndarray, str]]:
        """Train: the times of the training episodes' files; test: those of the test episode's file."""
        episode = np.array([self._episode_of[str(f)] for f in ds.attrs["files"]])[np.asarray(ds["file_id"].values)]
        return {
            "train": (np.flatnonzero(np.isin(episode, self.train_episodes_)), ",".join(self.train_episodes_)),
            "test": (np.flatnonzero(episode == self.test_episode_), self.test_episode_),
        }
