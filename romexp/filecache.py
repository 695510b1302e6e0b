"""The parts of romexp's content-addressed caches (the data cache, ``romexp.data.cache``, and the
fit cache, ``romexp.rom.cache``): content digests, checked atomic files and an exclusive lock.

- ``dataset_digest``: SHA-256 of an xarray dataset's content, read block by block;
- ``code_digest``: romexp's version and its Python sources; ``class_source_digest``: a user's class;
- ``write_atomic`` / ``read_checked``: a file of ``MAGIC + sha256(payload) + payload``, written to
  a temporary name and moved into place (``os.replace``), read back with its checksum verified;
- ``exclusive``: an exclusive ``flock`` (none where ``fcntl`` is missing).

Standard library, numpy and xarray, and from romexp only its version and ``romexp.kernels``' tag
(both read lazily): the caches of every layer build on it.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

MAGIC = b"ROMEXP-FIT-CACHE-1\n"
DIGEST_LEN = 32  # sha256


def _update_array(h, arr: np.ndarray) -> None:
    """The raw bytes (C order) of a block; object arrays (strings) by the repr of each element."""
    a = np.ascontiguousarray(arr)
    if a.dtype.kind == "O":
        for item in a.reshape(-1).tolist():
            h.update(repr(item).encode() + b"\0")
    else:
        h.update(a.tobytes())


def canon(value: Any) -> str:
    """Canonical JSON of a config value (sorted keys; anything else by its str)."""
    return json.dumps(value, sort_keys=True, default=str)


def dataset_digest(ds: xr.Dataset, chunk_bytes: int = 64 << 20) -> str:
    """SHA-256 of a dataset's content: names, dims, dtypes, values (coordinates and variables,
    read block by block along the first dimension, so a lazily opened dataset is never loaded
    whole) and attributes, all in a sorted order."""
    h = hashlib.sha256()
    h.update(canon(dict(ds.attrs)).encode())
    for group, names in (("coord", sorted(map(str, ds.coords))), ("var", sorted(map(str, ds.data_vars)))):
        for name in names:
            da = ds[name]
            h.update(f"{group}:{name}:{da.dims}:{da.dtype}:{da.shape}".encode())
            h.update(canon(dict(da.attrs)).encode())
            if da.ndim == 0 or da.nbytes <= chunk_bytes or da.dtype.kind == "O":
                _update_array(h, np.asarray(da.values))
                continue
            step = max(1, int(chunk_bytes // max(1, da.nbytes // da.shape[0])))
            for i in range(0, da.shape[0], step):
                _update_array(h, np.asarray(da.isel({da.dims[0]: slice(i, i + step)}).values))
    return h.hexdigest()


@functools.lru_cache(maxsize=1)
def code_digest() -> str:
    """romexp's version and the SHA-256 of its Python sources (computed once per process)."""
    import romexp

    root = Path(romexp.__file__).resolve().parent
    h = hashlib.sha256(romexp.__version__.encode())
    for f in sorted(root.rglob("*.py")):
        h.update(str(f.relative_to(root)).encode())
        h.update(f.read_bytes())
    return h.hexdigest()


def kernel_path() -> str:
    """The kernel path in use (``romexp.kernels.kernel_tag``: numba or plain Python), '?' if unknown."""
    try:
        from romexp.kernels import kernel_tag

        return kernel_tag()
    except Exception:  # provenance is a convenience; the key stays valid without it
        return "?"


def class_source_digest(cls: type) -> str:
    """SHA-256 of the source file of ``cls``'s module when it is not part of romexp ('' otherwise)."""
    import inspect

    mod = inspect.getmodule(cls)
    if mod is None or mod.__name__.split(".")[0] == "romexp":
        return ""
    try:
        src = inspect.getsourcefile(cls)
        return hashlib.sha256(Path(src).read_bytes()).hexdigest() if src else ""
    except (TypeError, OSError):
        return ""


def cache_path(cache_dir: str | os.PathLike, key: str) -> Path:
    """Where the entry of ``key`` lives: ``<cache_dir>/<key[:2]>/<key>.pkl``."""
    return Path(cache_dir) / key[:2] / f"{key}.pkl"


def write_atomic(path: Path, payload: bytes) -> None:
    """Write ``MAGIC + sha256(payload) + payload`` to ``path`` atomically (temp file + os.replace)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(MAGIC)
            fh.write(hashlib.sha256(payload).digest())
            fh.write(payload)
            fh.flush()
            os.fsync(fh.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp's 0600 would hide the file from other users' jobs
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def read_checked(path: Path) -> bytes | memoryview:
    """The payload of a cache file; ValueError when the header or the digest does not match."""
    raw = path.read_bytes()
    head = len(MAGIC) + DIGEST_LEN
    if len(raw) < head or not raw.startswith(MAGIC):
        raise ValueError("not a romexp cache file (bad header)")
    digest, payload = raw[len(MAGIC) : head], memoryview(raw)[head:]  # a view: no copy of a large payload
    if hashlib.sha256(payload).digest() != digest:
        raise ValueError(f"checksum mismatch ({len(payload)} payload bytes): truncated or corrupted")
    return payload


@contextlib.contextmanager
def exclusive(lock_path: Path) -> Iterator[None]:
    """An exclusive flock on ``lock_path`` (no lock where fcntl is missing)."""
    lock_path.parent.mkdir(parents=True, exist_ok=True)
    try:
        import fcntl
    except ImportError:  # Windows: concurrent misses may both fit (same result)
        yield
        return
    with open(lock_path, "a") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)
