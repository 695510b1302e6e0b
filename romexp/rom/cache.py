"""Content-addressed cache of fitted flow models: one fit per sweep.

Every job of a sweep over planners, estimators or seeds fits the same flow model on the same
training data. ``fit_cached(model, train, model_cfg, cache_dir)`` fits once and stores the
fitted model (a pickle) under a key that is the SHA-256 of

- the training data's content (``dataset_digest``: every variable's and coordinate's values,
  dtype, dims and the attributes; not the file names, so a copy of the data hits, and an
  edited file misses),
- the flow model's resolved config (``flow_model`` group, canonical JSON),
- romexp's version and a digest of romexp's own Python sources (an edited fit misses), the
  source file of the model's class when it lives outside romexp (a user's component), and the
  kernel path (numba or plain Python: results differ by round-off).

Later jobs with the same key load the fitted model instead of refitting. The cache directory
(config ``fit_cache.dir``: ``${paths.cache_dir}/fits``, i.e. ``$ROMEXP_CACHE_DIR/fits``, else
``~/.cache/romexp/fits``, beside the data cache; docs/paths.md) may be shared
by the jobs of a sweep on one machine or on a cluster's shared file system:

- a file is written to a temporary name in the same directory and moved into place with
  ``os.replace`` (atomic on POSIX), so a reader never sees a partial file;
- a miss takes an exclusive ``flock`` on ``<key>.lock`` while it fits, and checks the cache
  again once it holds the lock, so jobs that start together fit once and the others wait and
  load (where ``flock`` is unavailable, e.g. Windows, they may fit twice; the result is the same);
- a file carries a magic header and the SHA-256 of its payload: a truncated or corrupted file
  (or one from an incompatible pickle) is reported with a warning and refitted, and the new fit
  replaces it.

The outcome is ``CacheInfo`` (hit, key, path, load/fit time), which the experiment records on
the run (tag ``romexp.fit_cache``, metric ``fit_cache_hit``).
"""

from __future__ import annotations

import hashlib
import os
import pickle
import time
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import xarray as xr

from romexp.filecache import (
    cache_path,
    canon,
    class_source_digest,
    code_digest,
    dataset_digest,
    exclusive,
    kernel_path,
    read_checked,
    write_atomic,
)

__all__ = [
    "CacheInfo",
    "FitCacheWarning",
    "cache_key",
    "cache_path",
    "dataset_digest",
    "default_dir",
    "fit_cached",
    "read_checked",
    "write_atomic",
]


class FitCacheWarning(UserWarning):
    """A cache file could not be used (corrupted, unreadable): the model is refitted."""


@dataclass(frozen=True)
class CacheInfo:
    """What ``fit_cached`` did: ``hit`` (loaded) or not (fitted, and stored when ``stored``)."""

    hit: bool
    key: str
    path: Path | None
    seconds: float
    stored: bool = False
    note: str = ""


def cache_key(
    train: xr.Dataset, model_cfg: Mapping[str, Any], data_digest: str | None = None, model_cls: type | None = None
) -> str:
    """The cache key of fitting the model of ``model_cfg`` on ``train`` (module docstring)."""
    h = hashlib.sha256()
    h.update(b"data:" + (data_digest or dataset_digest(train)).encode())
    h.update(b"model:" + canon(dict(model_cfg)).encode())
    h.update(b"code:" + code_digest().encode())
    if model_cls is not None:
        h.update(b"class:" + class_source_digest(model_cls).encode())
    h.update(b"kernels:" + kernel_path().encode())
    return h.hexdigest()


def default_dir() -> Path:
    """``fits`` in romexp's cache directory (``romexp.paths.cache_dir``: $ROMEXP_CACHE_DIR, else the user cache)."""
    from romexp.paths import cache_dir

    return Path(cache_dir()) / "fits"


def _load(path: Path, expect_type: type) -> tuple[Any | None, str]:
    """(model, '') from a valid cache file, (None, why) when it is missing or unusable."""
    if not path.is_file():
        return None, ""
    try:
        model = pickle.loads(read_checked(path))
    except Exception as exc:
        return None, f"{type(exc).__name__}: {exc}"
    if type(model) is not expect_type:
        return None, f"holds a {type(model).__name__}, not a {expect_type.__name__}"
    return model, ""


def fit_cached(
    model: Any,
    train: xr.Dataset,
    model_cfg: Mapping[str, Any],
    cache_dir: str | os.PathLike | None = None,
    data_digest: str | None = None,
) -> tuple[Any, CacheInfo]:
    """The fitted model (``model`` itself after ``model.fit(train)`` on a miss, the stored one on a
    hit) and what happened. A model that cannot be pickled is fitted and used, not stored."""
    cache_dir = Path(cache_dir) if cache_dir is not None else default_dir()
    key = cache_key(train, model_cfg, data_digest, type(model))
    path = cache_path(cache_dir, key)
    t0 = time.perf_counter()
    cached, why = _load(path, type(model))
    if cached is not None:
        return cached, CacheInfo(True, key, path, time.perf_counter() - t0)
    with exclusive(path.with_suffix(".lock")):
        cached, why2 = _load(path, type(model))  # another job may have stored it while we waited
        if cached is not None:
            return cached, CacheInfo(True, key, path, time.perf_counter() - t0)
        why = why or why2
        if why:
            warnings.warn(
                f"fit cache: {path} is unusable ({why}); refitting the flow model and replacing it",
                FitCacheWarning,
                stacklevel=2,
            )
        t1 = time.perf_counter()
        model.fit(train)
        seconds = time.perf_counter() - t1
        try:
            payload = pickle.dumps(model, protocol=pickle.HIGHEST_PROTOCOL)
        except Exception as exc:  # e.g. a user's model holding a lambda: fitted every time
            note = f"not stored ({type(exc).__name__}: {exc})"
            return model, CacheInfo(False, key, None, seconds, stored=False, note=note)
        write_atomic(path, payload)
    return model, CacheInfo(False, key, path, seconds, stored=True, note="refitted: " + why if why else "")
