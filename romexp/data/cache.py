"""Content-addressed cache of loaded data sets: a sweep's jobs read their files' arrays once.

Loading the strato episodes (22 files: open, check, cut, sort, pair the forecast, project) takes
1.5-2 s of every job, while the closed loop of a short job takes 0.1 s. ``load_cached(source,
data_cfg, cache_dir)`` keeps what ``source.load()`` returned (the ``FlowData``, as a pickle) under
a key that is the SHA-256 of

- the content of every file the source reads (``source.cache_inputs()``: the files' bytes, by
  their resolved paths, in the source's order; an edited or replaced file misses),
- the source's resolved config (the ``data`` group, canonical JSON) and its class (with the
  class's source file when it lives outside romexp),
- romexp's version and a digest of its Python sources (``romexp.filecache.code_digest``).

Beside the data, an entry holds the digest of the training span's content
(``romexp.filecache.dataset_digest``), so the fit cache's key of a hit costs no second pass over
the arrays. Only sources that name their input files cache (``cache_inputs`` returns a list of
paths: ``ERA5Source``, ``StratoSource``); the built-in Navier-Stokes source keeps its own cache of
generated data, and a source without ``cache_inputs`` (or returning None) is loaded as before.

The directory is config ``data_cache.dir`` (``${paths.cache_dir}/data``, beside ``fits``); files
are written atomically and checked like the fit cache's (magic header, SHA-256 of the payload,
``romexp.filecache.write_atomic``); a miss holds an exclusive ``flock`` on ``<key>.lock`` while it
loads, so jobs that start together read the files once. An unusable file (truncated, corrupted,
another pickle) is reported by a ``DataCacheWarning``, loaded anew and replaced; a cache directory
that cannot be written is reported once and the data are used without storing them.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import pickle
import time
import warnings
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from romexp.data.contract import FlowData
from romexp.filecache import (
    cache_path,
    canon,
    class_source_digest,
    code_digest,
    dataset_digest,
    exclusive,
    read_checked,
    write_atomic,
)

MAGIC_KIND = "romexp-data-cache-1"
FILE_BLOCK = 8 << 20
MEMO_MAX_BYTES = 1 << 30
"""The largest data set (train + test bytes) a process keeps a copy of between its jobs."""


class DataCacheWarning(UserWarning):
    """A data-cache file could not be used or written: the data are loaded from the source files."""


@dataclass(frozen=True)
class DataCacheInfo:
    """What ``load_cached`` did: ``hit`` (read from the cache) or not (loaded, stored when ``stored``)."""

    hit: bool
    key: str
    path: Path | None
    seconds: float
    train_digest: str
    stored: bool = False


_FILE_DIGESTS: dict[tuple, str] = {}
"""(resolved path, device, inode, size, mtime_ns, ctime_ns) -> SHA-256 of the files this process has read."""
_MEMO: dict[str, tuple[FlowData, str]] = {}
"""The last entry this process loaded or stored (key -> (data, train digest)): a sweep's next job
in the same process (basic launcher, a joblib worker) gets a deep copy instead of a disk read."""


def file_digest(path: str | os.PathLike) -> str:
    """SHA-256 of a file's bytes, read in blocks; remembered for the process while the file's
    inode, size, modification and change times stay the same."""
    st = os.stat(path)
    sig = (str(Path(path).resolve()), st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns)
    if sig in _FILE_DIGESTS:
        return _FILE_DIGESTS[sig]
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(FILE_BLOCK), b""):
            h.update(block)
    _FILE_DIGESTS[sig] = h.hexdigest()
    return _FILE_DIGESTS[sig]


def _remember(key: str, data: FlowData, digest: str) -> tuple[FlowData, str]:
    """Keep (a private deep copy of) ``data`` as the process's last entry; returns (data, digest)."""
    _MEMO.clear()
    if data.train.nbytes + data.test.nbytes <= MEMO_MAX_BYTES:  # a large set is read again instead
        _MEMO[key] = (_copy(data), digest)
    return data, digest


def _copy(data: FlowData) -> FlowData:
    return FlowData(train=data.train.copy(deep=True), test=data.test.copy(deep=True))


def data_cache_key(source: Any, data_cfg: Mapping[str, Any], inputs: list[Path]) -> str:
    """The key of ``source``'s data: its input files' content, its config, its class and romexp's code."""
    cls = type(source)
    h = hashlib.sha256(MAGIC_KIND.encode())
    h.update(b"class:" + f"{cls.__module__}.{cls.__qualname__}:{class_source_digest(cls)}".encode())
    h.update(b"config:" + canon(dict(data_cfg)).encode())
    h.update(b"code:" + code_digest().encode())
    for p in inputs:
        h.update(b"file:" + str(Path(p).resolve()).encode() + b"\0" + file_digest(p).encode())
    return h.hexdigest()


def _read(path: Path) -> tuple[tuple[FlowData, str] | None, str]:
    """((data, train digest), '') from a valid entry; (None, why) when missing or unusable."""
    if not path.is_file():
        return None, ""
    try:
        entry = pickle.loads(read_checked(path))
    except Exception as exc:
        return None, f"{type(exc).__name__}: {exc}"
    if not (isinstance(entry, dict) and isinstance(entry.get("data"), FlowData) and entry.get("train_digest")):
        return None, f"holds a {type(entry).__name__}, not a romexp data-cache entry"
    return (entry["data"], str(entry["train_digest"])), ""


def load_cached(
    source: Any, data_cfg: Mapping[str, Any], cache_dir: str | os.PathLike | None = None
) -> tuple[FlowData, DataCacheInfo | None]:
    """``source.load()`` through the cache (module docstring): (data, what happened), or
    (``source.load()``, None) for a source that does not name its input files."""
    inputs_of = getattr(source, "cache_inputs", None)
    inputs = inputs_of() if callable(inputs_of) else None
    if inputs is None:
        return source.load(), None
    t0 = time.perf_counter()
    cache_dir = Path(cache_dir) if cache_dir not in (None, "") else default_dir()
    key = data_cache_key(source, data_cfg, list(inputs))
    path = cache_path(cache_dir, key)
    if key in _MEMO and path.is_file():  # an earlier job of this process: a copy, no read
        data, digest = _MEMO[key]
        return _copy(data), DataCacheInfo(True, key, path, time.perf_counter() - t0, digest)
    found, why = _read(path)
    if found is None:
        with _lock_or_none(path.with_suffix(".lock")) as locked:
            if locked:
                found, why2 = _read(path)  # another job may have stored it while we waited
                why = why or why2
            if found is None:
                return _load_and_store(source, key, path if locked else None, why, t0)
    data, digest = _remember(key, *found)
    return data, DataCacheInfo(True, key, path, time.perf_counter() - t0, digest)


def _load_and_store(source: Any, key: str, path: Path | None, why: str, t0: float) -> tuple[FlowData, DataCacheInfo]:
    """A miss: the source's data, stored under ``path`` (None: not writable, not stored)."""
    if why:
        warnings.warn(
            f"data cache: {path} is unusable ({why}); loading the data files and replacing it", DataCacheWarning, 3
        )
    data = source.load()
    digest = dataset_digest(data.train)
    stored = False
    if path is not None:
        payload = pickle.dumps({"data": data, "train_digest": digest}, protocol=pickle.HIGHEST_PROTOCOL)
        try:
            write_atomic(path, payload)
            stored = True
            _remember(key, data, digest)
        except OSError as exc:  # a full or read-only disk: the data are still used
            warnings.warn(f"data cache: cannot write {path} ({exc}); the data are not cached", DataCacheWarning, 3)
    return data, DataCacheInfo(False, key, path if stored else None, time.perf_counter() - t0, digest, stored)


@contextlib.contextmanager
def _lock_or_none(lock_path: Path) -> Iterator[bool]:
    """An exclusive lock on ``lock_path`` (``romexp.filecache.exclusive``); False (after a warning) when the cache
    directory cannot be created or written."""
    stack = contextlib.ExitStack()
    try:
        stack.enter_context(exclusive(lock_path))
    except OSError as exc:
        warnings.warn(
            f"data cache: cannot use {lock_path.parent.parent} ({exc}); the data are not cached", DataCacheWarning, 4
        )
        yield False
        return
    with stack:
        yield True


def default_dir() -> Path:
    """``data`` in romexp's cache directory (``romexp.paths.cache_dir``), beside ``fits``."""
    from romexp.paths import cache_dir

    return Path(cache_dir()) / "data"
