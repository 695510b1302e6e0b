"""data=strato: episodes of forecast/truth pairs read with the ERA5 reader.

The real set (../shared/data/strato or $ROMEXP_STRATO_DIR) is read when present; the split and
error logic is also checked on a small fake set of the same layout the test writes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from helpers.era5_files import write_era5
from romexp.data.era5 import ERA5Error
from romexp.data.strato import ENV_DIR, StratoSource, strato_dir

REAL = strato_dir()
needs_real = pytest.mark.skipif(
    not (REAL / "truth_20240101.nc").is_file(),
    reason=f"the strato data set is not at {REAL} (set ${ENV_DIR} to its folder)",
)


@pytest.fixture(scope="module")
def real():
    return StratoSource(str(REAL), train_episodes=["2024-01-01", 1], test_episode="2024-01-07").load()


@needs_real
def test_real_episodes_shapes_pairing_and_segments(real):
    tr, te = real.train, real.test
    assert tr.sizes == {"time": 96, "z": 10, "y": 21, "x": 21} and te.sizes == {"time": 48, "z": 10, "y": 21, "x": 21}
    # two training episodes, two segments, never joined; time since the first episode's 00 UTC
    np.testing.assert_array_equal(tr["segment"].values, [0] * 48 + [1] * 48)
    assert tr.attrs["t0"] == "2024-01-01T00:00:00" and tr["time"].values[48] == 3 * 86400.0
    np.testing.assert_array_equal(tr["forecast_issue"].values, [0.0] * 48 + [3 * 86400.0] * 48)
    # the test span is one whole episode from its time 0
    assert te.attrs["t0"] == "2024-01-07T00:00:00" and te.attrs["forecast_issue_time"] == 0.0
    np.testing.assert_array_equal(te["time"].values, np.arange(48) * 3600.0)
    assert np.all(te["segment"].values == 0)
    # pairing: the forecast and the truth at 2024-01-07 13:00, 70 hPa, 50.79 N, 79.46 W are the files'
    with xr.open_dataset(REAL / "forecast_20240107.nc") as f, xr.open_dataset(REAL / "truth_20240107.nc") as t:
        sel = dict(valid_time=np.datetime64("2024-01-07T13:00"), pressure_level=70.0)
        fu, tu = f["u"].sel(**sel).values, t["u"].sel(**sel).values  # (lat north->south, lon)
        lat = f["latitude"].values
    iz = int(np.flatnonzero(te["pressure"].values == 7000.0)[0])
    iy = int(np.argmin(np.abs(te["lat"].values - lat[3])))
    np.testing.assert_allclose(te["forecast_u"].values[13, iz, iy, 5], fu[3, 5], atol=1e-6)
    np.testing.assert_allclose(te["u"].values[13, iz, iy, 5], tu[3, 5], atol=1e-6)
    # the forecast error is about 1 m/s rms (docs/data.md), not zero and not the wind itself
    for ds in (tr, te):
        err = np.sqrt(
            np.mean((ds["forecast_u"].values - ds["u"].values) ** 2 + (ds["forecast_v"].values - ds["v"].values) ** 2)
            / 2
        )
        assert 0.7 < err < 1.4, err
    wind = np.sqrt(np.mean(te["u"].values ** 2 + te["v"].values ** 2) / 2)
    assert wind > 3 * err
    # ~14-20.6 km, +-500 km
    assert 13.5e3 < te["z"].values[0] < 14.5e3 and 20e3 < te["z"].values[-1] < 21e3
    assert te["x"].values[-1] == pytest.approx(500e3, rel=0.01)


@needs_real
def test_default_split_and_the_preset(monkeypatch):
    train, test = StratoSource(str(REAL)).select()
    assert train == [
        "2024-01-01",
        "2024-01-04",
        "2024-01-07",
        "2024-01-10",
        "2024-01-13",
        "2024-01-16",
        "2024-01-19",
        "2024-01-22",
        "2024-01-25",
        "2024-01-28",
    ]
    assert test == "2024-01-31"
    from hydra import compose, initialize_config_dir
    from hydra.utils import instantiate

    monkeypatch.setenv(ENV_DIR, str(REAL))
    conf = str(Path(__file__).resolve().parents[2] / "romexp" / "conf")
    with initialize_config_dir(config_dir=conf, version_base="1.3"):
        cfg = compose("config", overrides=["data=strato", "data.test_episode=2024-02-27"])
    s = instantiate(cfg.data, _convert_="all")
    assert isinstance(s, StratoSource) and s.select()[1] == "2024-02-27" and len(s.train_episodes_) == 10
    assert s.dir_ == str(REAL.resolve()) and len(s.forecast_paths) == 11


def _fake(folder: Path, dates=("2024-01-01", "2024-01-02", "2024-01-05")) -> Path:
    """A strato-like set: truth/forecast pairs (the forecast = truth + 1 m/s); the first episode runs
    0-23 UTC, so that it touches the second (0-2 UTC of the next day) without a gap."""
    folder.mkdir(parents=True, exist_ok=True)
    for i, d in enumerate(dates):
        tag, hours = d.replace("-", ""), tuple(range(24 if i == 0 else 3))
        write_era5(folder / f"truth_{tag}.nc", dates=(d,), hours=hours, seed=i, variables=("u", "v", "z"))
        write_era5(
            folder / f"forecast_{tag}.nc",
            dates=(d,),
            hours=hours,
            seed=i,
            variables=("u", "v", "z"),
            mutate=lambda ds: ds.assign(u=ds["u"] + 1.0),
        )
    return folder


def test_touching_episodes_stay_separate_segments(tmp_path):
    d = _fake(tmp_path / "s")
    data = StratoSource(str(d), train_episodes=[0, "20240102"], test_episode="2024-01-05").load()
    tr, te = data.train, data.test
    np.testing.assert_array_equal(np.diff(tr["time"].values), 3600.0)  # no gap between the episodes ...
    np.testing.assert_array_equal(tr["segment"].values, [0] * 24 + [1] * 3)  # ... and still two segments
    np.testing.assert_array_equal(tr["forecast_issue"].values, [0.0] * 24 + [86400.0] * 3)
    np.testing.assert_array_equal(te["time"].values, [0.0, 3600.0, 7200.0])
    assert te.attrs["t0"] == "2024-01-05T00:00:00" and te.attrs["forecast_issue_time"] == 0.0
    np.testing.assert_allclose(te["forecast_u"].values - te["u"].values, 1.0, atol=1e-3)
    # the plain ERA5 source joins the same two files into one segment (days of one series)
    from romexp.data.era5 import ERA5Source

    era5 = ERA5Source([str(d / "truth_20240101.nc"), str(d / "truth_20240102.nc"), str(d / "truth_20240105.nc")]).load()
    np.testing.assert_array_equal(era5.train["segment"].values, [0] * 27)


def test_bad_strato_settings_are_one_clear_line(tmp_path, monkeypatch):
    d = _fake(tmp_path / "s")
    with pytest.raises(ERA5Error, match=r"data\.test_episode=0 \(2024-01-01\) is also a training episode"):
        StratoSource(str(d), train_episodes=[0, 1], test_episode=0).select()
    with pytest.raises(
        ERA5Error,
        match=r"data\.test_episode='2023-01-01': no episode of that date; the episodes "
        r"start on 2024-01-01, 2024-01-02, 2024-01-05",
    ):
        StratoSource(str(d), test_episode="2023-01-01").select()
    with pytest.raises(ERA5Error, match=r"data\.test_episode=7: episode index out of range 0\.\.2"):
        StratoSource(str(d), test_episode=7).select()
    with pytest.raises(ERA5Error, match=r"data\.dir: .*nowhere \(data\.dir\) is not a directory; set data\.dir="):
        StratoSource(str(tmp_path / "nowhere")).select()
    monkeypatch.setenv(ENV_DIR, str(tmp_path / "elsewhere"))
    with pytest.raises(ERA5Error, match=r"elsewhere \(\$ROMEXP_STRATO_DIR\) is not a directory"):
        StratoSource().select()
    (d / "forecast_20240105.nc").unlink()
    with pytest.raises(
        ERA5Error, match=r"truth_20240105\.nc: episode 20240105 has no forecast file forecast_20240105\.nc"
    ):
        StratoSource(str(d)).select()


def test_error_scale_multiplies_the_forecast_error_and_nothing_else(tmp_path):
    d = _fake(tmp_path / "s")
    kw = dict(train_episodes=[0, 1], test_episode=2)
    base = StratoSource(str(d), **kw).load()
    twice = StratoSource(str(d), error_scale=2.5, **kw).load()
    for a, b in ((base.train, twice.train), (base.test, twice.test)):
        np.testing.assert_allclose(b["u"] - b["forecast_u"], 2.5 * (a["u"] - a["forecast_u"]), atol=1e-9)
        np.testing.assert_allclose(b["v"], a["v"], atol=1e-12)  # v has no error in the fake: unchanged
        np.testing.assert_array_equal(b["forecast_u"], a["forecast_u"])
        assert b.attrs["error_scale"] == 2.5 and b["u"].attrs == a["u"].attrs
    zero = StratoSource(str(d), error_scale=0.0, **kw).load()
    np.testing.assert_allclose(zero.test["u"], zero.test["forecast_u"], atol=1e-12)  # a perfect forecast
    for bad in (-1.0, float("nan"), True, "2"):
        with pytest.raises(ERA5Error, match=r"data\.error_scale=.*must be a number >= 0"):
            StratoSource(str(d), error_scale=bad)


def test_strato_errors_hint_at_data_dir_and_the_altitude_names_its_key(tmp_path):
    from romexp.cli import user_message
    from romexp.data.strato import StratoError

    with pytest.raises(StratoError) as info:
        StratoSource(str(tmp_path / "nowhere")).select()
    msg = user_message(info.value)
    assert msg is not None and "hint: check data.dir" in msg and "data.paths" not in msg
    # an error of the ERA5 reader under data=strato: the scenario key first, the strato class (hint)
    d = _fake(tmp_path / "s")
    check = {"alt_min_km": None, "alt_max_km": None, "start_alt_km": 99.0}
    with pytest.raises(StratoError, match=r"^scenario\.start_alt_km=99: outside the data's altitudes") as info:
        StratoSource(str(d), train_episodes=[0], test_episode=2, check_altitudes_km=check).load()
    msg = user_message(info.value)
    assert msg is not None and "data.paths" not in msg and "experiment=strato_48h" in msg
