"""The data cache (romexp.data.cache): a hit returns the very arrays a fresh load gives, a changed
file, config or split misses, a damaged file is replaced, a source without input files is not
cached; and the record on the run (tag romexp.data_cache, metric data_cache_hit) through ``romexp``."""

from __future__ import annotations

import json
import os
import pickle
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from helpers.cli import store_template, tiny_cache  # noqa: F401  (fixtures)
from helpers.era5_files import write_era5
from romexp.data import cache as dc
from romexp.data.strato import StratoSource
from romexp.filecache import dataset_digest

DATES = ("2024-01-01", "2024-01-04", "2024-01-07")


def _fake(folder: Path, dates=DATES) -> Path:
    """A strato-like set: truth/forecast pairs of 4 hourly times each (forecast = truth + 1 m/s)."""
    folder.mkdir(parents=True, exist_ok=True)
    for i, d in enumerate(dates):
        tag = d.replace("-", "")
        for kind, shift in (("truth", 0.0), ("forecast", 1.0)):
            write_era5(
                folder / f"{kind}_{tag}.nc",
                dates=(d,),
                hours=(0, 1, 2, 3),
                seed=i,
                variables=("u", "v", "z"),
                mutate=lambda ds, s=shift: ds.assign(u=ds["u"] + s),
            )
    return folder


class Counting(StratoSource):
    """A StratoSource that counts its loads from the files."""

    loads = 0

    def load(self):
        type(self).loads += 1
        return super().load()


def _cfg(folder: Path, **kw) -> dict:
    return {"dir": str(folder), "train_episodes": [0, 1], "test_episode": 2, **kw}


def _source(folder: Path, **kw) -> Counting:
    c = _cfg(folder, **kw)
    return Counting(c["dir"], train_episodes=c["train_episodes"], test_episode=c["test_episode"])


@pytest.fixture(autouse=True)
def _fresh_process_state():
    """Every test starts as a new process would: no remembered entry, no remembered file digests."""
    dc._MEMO.clear()
    dc._FILE_DIGESTS.clear()
    Counting.loads = 0
    yield
    dc._MEMO.clear()
    dc._FILE_DIGESTS.clear()


def _same(a, b) -> None:
    xr.testing.assert_identical(a.train, b.train)
    xr.testing.assert_identical(a.test, b.test)
    assert a.train.attrs == b.train.attrs and a.test.attrs == b.test.attrs


def test_a_hit_returns_the_arrays_of_a_fresh_load_without_reading_the_files(tmp_path):
    folder, cache = _fake(tmp_path / "strato"), tmp_path / "cache"
    fresh = _source(folder).load()
    d1, i1 = dc.load_cached(_source(folder), _cfg(folder), cache)
    assert not i1.hit and i1.stored and i1.path.is_file() and Counting.loads == 2
    assert i1.train_digest == dataset_digest(fresh.train)
    _same(d1, fresh)
    d2, i2 = dc.load_cached(_source(folder), _cfg(folder), cache)  # same process: the remembered copy
    assert i2.hit and i2.key == i1.key and Counting.loads == 2
    _same(d2, fresh)
    dc._MEMO.clear()  # another process: the file
    d3, i3 = dc.load_cached(_source(folder), _cfg(folder), cache)
    assert i3.hit and i3.train_digest == i1.train_digest and Counting.loads == 2
    _same(d3, fresh)
    for a, b in ((d2, d3), (d1, d2)):  # copies, never the same arrays
        assert not np.shares_memory(a.train["u"].values, b.train["u"].values)


def test_a_job_that_changes_its_data_does_not_change_the_next_jobs(tmp_path):
    folder, cache = _fake(tmp_path / "strato"), tmp_path / "cache"
    d1, _ = dc.load_cached(_source(folder), _cfg(folder), cache)
    want = d1.train["u"].values.copy()
    d1.train["u"].values[...] = 0.0
    d1.test.attrs["t0"] = "changed"
    d2, info = dc.load_cached(_source(folder), _cfg(folder), cache)
    assert info.hit and np.array_equal(d2.train["u"].values, want) and d2.test.attrs["t0"] != "changed"


def test_changed_config_split_or_file_misses(tmp_path):
    folder, cache = _fake(tmp_path / "strato"), tmp_path / "cache"
    _, base = dc.load_cached(_source(folder), _cfg(folder), cache)
    _, cfg = dc.load_cached(_source(folder), _cfg(folder, error_scale=1.0, hours=None), cache)
    assert not cfg.hit and cfg.key != base.key  # another config (even one that loads the same data)
    split_kw = {"train_episodes": [0], "test_episode": 1}
    _, split = dc.load_cached(_source(folder, **split_kw), _cfg(folder, **split_kw), cache)
    assert not split.hit and split.key not in (base.key, cfg.key)
    # an edited file (same name, same size class, new content) misses and gives the new values
    f = folder / "truth_20240101.nc"
    ds = xr.load_dataset(f)
    os.chmod(f, 0o644)
    ds.assign(u=ds["u"] + 0.5).to_netcdf(f)
    d, edited = dc.load_cached(_source(folder), _cfg(folder), cache)
    assert not edited.hit and edited.key != base.key
    _same(d, _source(folder).load())
    _, again = dc.load_cached(_source(folder), _cfg(folder), cache)
    assert again.hit and again.key == edited.key


def test_a_damaged_file_is_reported_loaded_anew_and_replaced(tmp_path):
    folder, cache = _fake(tmp_path / "strato"), tmp_path / "cache"
    fresh, info = dc.load_cached(_source(folder), _cfg(folder), cache)
    raw = info.path.read_bytes()
    info.path.write_bytes(raw[: len(raw) // 2])  # truncated
    dc._MEMO.clear()
    with pytest.warns(dc.DataCacheWarning, match="unusable"):
        d, again = dc.load_cached(_source(folder), _cfg(folder), cache)
    assert not again.hit and again.stored and Counting.loads == 2
    _same(d, fresh)
    dc._MEMO.clear()
    _, hit = dc.load_cached(_source(folder), _cfg(folder), cache)
    assert hit.hit  # the replacement is valid
    from romexp.filecache import write_atomic

    write_atomic(info.path, pickle.dumps({"something": "else"}))  # a valid file of another kind
    dc._MEMO.clear()
    with pytest.warns(dc.DataCacheWarning, match="not a romexp data-cache entry"):
        _, other = dc.load_cached(_source(folder), _cfg(folder), cache)
    assert not other.hit


def test_an_unwritable_cache_still_delivers_the_data(tmp_path):
    folder = _fake(tmp_path / "strato")
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    with pytest.warns(dc.DataCacheWarning, match="cannot use"):
        d, info = dc.load_cached(_source(folder), _cfg(folder), blocker / "cache")
    assert not info.hit and not info.stored and info.path is None
    _same(d, _source(folder).load())


def test_a_source_without_input_files_is_loaded_as_before(tmp_path):
    class Plain:
        def load(self):
            return "loaded"

    assert dc.load_cached(Plain(), {}, tmp_path) == ("loaded", None)
    assert not tmp_path.joinpath("00").exists() and not list(tmp_path.iterdir())


def test_file_digests_follow_the_file(tmp_path):
    f = tmp_path / "a.bin"
    f.write_bytes(b"one")
    d1 = dc.file_digest(f)
    f.write_bytes(b"two")  # new content, new size/mtime: hashed again
    assert dc.file_digest(f) != d1
    f.write_bytes(b"one")
    assert dc.file_digest(f) == d1


# -- through the romexp command ------------------------------------------------------------


@pytest.mark.slow
def test_second_run_hits_the_data_cache_with_identical_metrics(tmp_path, tiny_cache, store_template):
    from helpers.cli import all_runs, is_timing, run_romexp, seed_store

    folder = _fake(tmp_path / "strato")
    root = seed_store(tmp_path / "root", store_template)
    args = [
        "data=strato",
        f"data.dir={folder}",
        "data.train_episodes=[0,1]",
        "data.test_episode=2",
        "scenario.start_alt_km=17",
        "scenario.alt_min_km=16",
        "scenario.alt_max_km=20",
        "scenario.duration_h=2",
        "scenario.radius_km=20",
        "planner=hold",
        "flow_model.n_modes=3",
        "figures=false",
        "skill.enabled=false",
        f"data_cache.dir={tmp_path / 'data'}",
        f"fit_cache.dir={tmp_path / 'fits'}",
    ]
    runs = []
    for i in range(2):
        r = run_romexp(args, root, tiny_cache, timeout=900)
        assert r.returncode == 0, r.stderr[-2000:]
        (root / "run").rename(root / f"run{i}")
        runs.append(json.loads((root / f"run{i}" / "metrics.json").read_text()))
    first, second = runs
    assert (first["data_cache_hit"], second["data_cache_hit"]) == (0, 1)
    assert (first["fit_cache_hit"], second["fit_cache_hit"]) == (0, 1)
    same = {k: v for k, v in first.items() if not is_timing(k) and not k.endswith("_cache_hit")}
    assert same == {k: second[k] for k in same}  # to the bit, only timings differ
    for m in runs:  # the overhead beyond the closed loop, measured in the job
        assert m["job_time_s"] >= m["runtime_s"] + m["data_time_s"] + m["fit_time_s"]
        assert m["overhead_s"] == pytest.approx(m["job_time_s"] - m["runtime_s"])
    tags = sorted(
        (r.info.start_time, r.data.tags["romexp.data_cache"], r.data.metrics["overhead_s"]) for r in all_runs(root)
    )
    assert [t[1] for t in tags] == ["miss", "hit"] and all(t[2] > 0 for t in tags)
