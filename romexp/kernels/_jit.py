"""The one decorator of the kernels: numba ``njit`` with an on-disk cache, or the plain function.

``njit(cache=True, error_model="numpy")``: compiled on the first call and cached next to the
source (``__pycache__``, or ``$NUMBA_CACHE_DIR``), so later processes load the machine code
instead of compiling; ``error_model="numpy"`` gives IEEE results for a division by zero
(inf/nan, as C and NumPy), not a ZeroDivisionError. No ``fastmath``: the kernels then agree
with the NumPy references of the tests to round-off.

With ``ROMEXP_NUMBA=0`` (or numba's own ``NUMBA_DISABLE_JIT=1``) the decorated source runs as
ordinary Python on NumPy arrays: the same code, slower (``romexp.kernels.info`` says so).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import TypeVar

import numba

F = TypeVar("F", bound=Callable)

_OFF = ("0", "false", "no", "off")


def jit_disabled_reason() -> str:
    """Why the kernels run as Python ('' when they are compiled)."""
    if os.environ.get("ROMEXP_NUMBA", "1").strip().lower() in _OFF:
        return "ROMEXP_NUMBA=0"
    if numba.config.DISABLE_JIT:  # type: ignore[attr-defined]  # numba.config sets it from the environment at import
        return "NUMBA_DISABLE_JIT=1"
    return ""


_DISABLED = bool(jit_disabled_reason())


def njit(fn: F | None = None, **options):
    """``numba.njit(cache=True, error_model="numpy", **options)``, or ``fn`` itself when the JIT
    is off; usable bare (``@njit``) or with numba options (``@njit(fastmath={"contract"})``)."""

    def wrap(f: F) -> F:
        if _DISABLED:
            return f
        return numba.njit(cache=True, error_model="numpy", **options)(f)

    return wrap if fn is None else wrap(fn)
