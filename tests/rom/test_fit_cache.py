"""The fit cache (romexp.rom.cache): keys, hits, misses, corrupted files, concurrent jobs, and the
record on the run (tag romexp.fit_cache, metric fit_cache_hit) through the ``romexp`` command."""

from __future__ import annotations

import json
import multiprocessing as mp
import pickle
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from helpers.cli import store_template, tiny_cache  # noqa: F401  (fixtures)
from romexp.rom import cache as fc


def _ds(seed=0, nt=6):
    rng = np.random.default_rng(seed)
    return xr.Dataset(
        {"u": (("time", "z", "y", "x"), rng.normal(size=(nt, 2, 3, 4)), {"units": "m s-1"})},
        coords={"time": np.arange(nt) * 3600.0, "z": [1.0, 2.0], "y": [0.0, 1.0, 2.0], "x": np.arange(4.0)},
        attrs={"source": "test"},
    )


class Counting:
    """A picklable 'flow model' that counts its fits (the count travels in the pickle)."""

    fits_in_process = 0

    def __init__(self, k=1):
        self.k = k

    def fit(self, train):
        type(self).fits_in_process += 1
        self.mean_ = float(train["u"].mean()) * self.k
        return self


def test_dataset_digest_is_content_not_identity():
    a, b = _ds(0), _ds(0)
    assert fc.dataset_digest(a) == fc.dataset_digest(b)  # equal content, other objects
    c = _ds(0)
    c["u"][0, 0, 0, 0] += 1e-12
    assert fc.dataset_digest(c) != fc.dataset_digest(a)  # one value changed
    d = _ds(0)
    d.attrs["source"] = "other"
    assert fc.dataset_digest(d) != fc.dataset_digest(a)
    e = _ds(0).assign_coords(x=np.arange(4.0) + 1)
    assert fc.dataset_digest(e) != fc.dataset_digest(a)
    # blockwise hashing of a large variable gives the same digest whatever the block size
    assert fc.dataset_digest(a, chunk_bytes=64) == fc.dataset_digest(a, chunk_bytes=1 << 30)


def test_hit_miss_and_key(tmp_path):
    train = _ds(1)
    m1, info1 = fc.fit_cached(Counting(), train, {"k": 1}, tmp_path)
    assert not info1.hit and info1.stored and info1.path.is_file()
    m2, info2 = fc.fit_cached(Counting(), _ds(1), {"k": 1}, tmp_path)
    assert info2.hit and info2.key == info1.key and m2.mean_ == m1.mean_
    assert m2 is not m1
    _, info3 = fc.fit_cached(Counting(2), train, {"k": 2}, tmp_path)  # another flow-model config
    assert not info3.hit and info3.key != info1.key
    _, info4 = fc.fit_cached(Counting(), _ds(2), {"k": 1}, tmp_path)  # other training data
    assert not info4.hit and info4.key != info1.key


@pytest.mark.parametrize("damage", ["truncate", "flip", "garbage"])
def test_corrupted_file_is_refitted_with_a_warning(tmp_path, damage):
    train = _ds(3)
    _, info = fc.fit_cached(Counting(), train, {"k": 1}, tmp_path)
    raw = info.path.read_bytes()
    if damage == "truncate":
        info.path.write_bytes(raw[: len(raw) // 2])
    elif damage == "flip":
        info.path.write_bytes(raw[:-3] + bytes([raw[-3] ^ 0xFF]) + raw[-2:])
    else:
        info.path.write_bytes(b"not a cache file")
    before = Counting.fits_in_process
    with pytest.warns(fc.FitCacheWarning, match="unusable"):
        _, info2 = fc.fit_cached(Counting(), train, {"k": 1}, tmp_path)
    assert not info2.hit and Counting.fits_in_process == before + 1 and "refitted" in info2.note
    assert fc.read_checked(info2.path)  # replaced by a valid file
    _, info3 = fc.fit_cached(Counting(), train, {"k": 1}, tmp_path)
    assert info3.hit


def test_wrong_type_in_file_is_a_miss(tmp_path):
    train = _ds(4)
    key = fc.cache_key(train, {"k": 1}, model_cls=Counting)
    fc.write_atomic(fc.cache_path(tmp_path, key), pickle.dumps({"not": "a model"}))
    with pytest.warns(fc.FitCacheWarning, match="holds a dict"):
        _, info = fc.fit_cached(Counting(), train, {"k": 1}, tmp_path)
    assert not info.hit


class Unpicklable(Counting):
    def fit(self, train):
        super().fit(train)
        self.f = lambda x: x
        return self


def test_unpicklable_model_is_used_not_stored(tmp_path):
    m, info = fc.fit_cached(Unpicklable(), _ds(5), {"k": 1}, tmp_path)
    assert not info.hit and not info.stored and "not stored" in info.note and m.mean_ is not None
    assert not list(tmp_path.rglob("*.pkl"))


class SlowFit(Counting):
    def fit(self, train):
        import time

        time.sleep(1.0)  # long enough that the jobs overlap
        return super().fit(train)


def _worker(args):
    cache_dir, out = args
    model, info = fc.fit_cached(SlowFit(), _ds(7), {"slow": True}, cache_dir)
    Path(out).write_text(json.dumps({"hit": info.hit, "mean": model.mean_}))


def test_concurrent_jobs_fit_once(tmp_path):
    ctx = mp.get_context("fork")
    outs = [tmp_path / f"w{i}.json" for i in range(3)]
    procs = [ctx.Process(target=_worker, args=((tmp_path / "cache", o),)) for o in outs]
    for p in procs:
        p.start()
    for p in procs:
        p.join(60)
        assert p.exitcode == 0
    res = [json.loads(o.read_text()) for o in outs]
    assert sorted(r["hit"] for r in res) == [False, True, True]  # one fit, two waited and loaded
    assert len({r["mean"] for r in res}) == 1
    assert not list((tmp_path / "cache").rglob("*.tmp"))  # no temporary file left behind


# -- through the romexp command ------------------------------------------------------------


@pytest.mark.slow
def test_second_run_hits_with_identical_metrics_and_a_changed_key_misses(tmp_path, tiny_cache, store_template):
    from helpers.cli import FAST, all_runs, is_timing, run_romexp, seed_store

    root = seed_store(tmp_path / "root", store_template)
    fits = tmp_path / "fits"
    runs = []
    for i, extra in enumerate([[], [], ["flow_model.bound_factor=4.0"]]):
        r = run_romexp([*FAST, *extra, f"fit_cache.dir={fits}"], root, tiny_cache, timeout=900)
        assert r.returncode == 0, r.stderr[-2000:]
        (root / "run").rename(root / f"run{i}")
        runs.append(json.loads((root / f"run{i}" / "metrics.json").read_text()))
    first, second, changed = runs
    assert (first["fit_cache_hit"], second["fit_cache_hit"], changed["fit_cache_hit"]) == (0, 1, 0)
    same = {k: v for k, v in first.items() if not is_timing(k) and k != "fit_cache_hit"}
    assert same == {k: second[k] for k in same}  # to the bit, only timings differ
    assert len(list(fits.rglob("*.pkl"))) == 2
    tags = sorted(
        (r.info.start_time, r.data.tags["romexp.fit_cache"], r.data.metrics["fit_cache_hit"]) for r in all_runs(root)
    )
    assert [t[1:] for t in tags] == [("miss", 0.0), ("hit", 1.0), ("miss", 0.0)]


@pytest.mark.slow
def test_fit_cache_off_fits_every_time(tmp_path, tiny_cache):
    from helpers.cli import FAST, run_romexp

    root = tmp_path / "root"
    r = run_romexp(
        [*FAST, "fit_cache.enabled=false", f"fit_cache.dir={tmp_path / 'fits'}", "tracking=none"],
        root,
        tiny_cache,
        tracked=False,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    assert "fit_cache_hit" not in json.loads((root / "run" / "metrics.json").read_text())
    assert not (tmp_path / "fits").exists()
