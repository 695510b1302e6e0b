"""Process-level runtime helpers shared by the planners and the closed loop (no CasADi here).

- ``single_thread_blas``: limit BLAS to one thread. Multi-threaded OpenBLAS on the planners'
  small matrices (N x N, N <= ~100) was far slower than serial on shared cores
  (benchmarks/results/timings.md).
- ``quiet_stdout``: silence stdout at the C and the Python level (qpOASES prints a banner
  when a solver is created).
"""

from __future__ import annotations

import contextlib
import io
import os
import sys
from collections.abc import Iterator

_BLAS_CONTROLLER = None
_BLAS_DEPTH = 0


@contextlib.contextmanager
def single_thread_blas() -> Iterator[None]:
    """Context limiting BLAS to one thread (threadpoolctl); a no-op when threadpoolctl is missing.

    Re-entrant and cheap when nested: entering threadpoolctl's limit is not free, so the
    closed loop holds it once for the whole run and each ``plan`` inside it skips it.
    """
    global _BLAS_CONTROLLER, _BLAS_DEPTH
    if _BLAS_DEPTH > 0:
        _BLAS_DEPTH += 1
        try:
            yield
        finally:
            _BLAS_DEPTH -= 1
        return
    ctx: contextlib.AbstractContextManager = contextlib.nullcontext()
    try:
        if _BLAS_CONTROLLER is None:
            from threadpoolctl import ThreadpoolController

            _BLAS_CONTROLLER = ThreadpoolController()
        ctx = _BLAS_CONTROLLER.limit(limits=1, user_api="blas")
    except Exception:  # threadpoolctl missing or failing: run as is
        pass
    with ctx:
        _BLAS_DEPTH += 1
        try:
            yield
        finally:
            _BLAS_DEPTH -= 1


def blas_depth() -> int:
    """How many ``single_thread_blas`` contexts are open (0: BLAS runs unrestricted)."""
    return _BLAS_DEPTH


def _c_fflush() -> None:
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except Exception:
        pass


@contextlib.contextmanager
def quiet_stdout() -> Iterator[None]:
    """Silence stdout, C level (file descriptor 1) and Python level (``sys.stdout``)."""
    try:
        sys.stdout.flush()
        saved = os.dup(1)
        devnull = os.open(os.devnull, os.O_WRONLY)
    except Exception:
        with contextlib.redirect_stdout(io.StringIO()):
            yield
        return
    os.dup2(devnull, 1)
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            yield
    finally:
        _c_fflush()  # what the C library buffered must go to /dev/null, not to the restored fd
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)
