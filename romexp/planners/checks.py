"""The one way planners check their constructor parameters, with one message style:
``<key> must be <what is allowed>, got <value>`` (a ``ValueError``; the config key is the
parameter's name, so the message names what to change)."""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np


def check_int(key: str, value, lo: int, hi: int | None = None, odd: bool = False) -> int:
    """``value`` as an int in [lo, hi] (odd when ``odd``), else a ValueError naming ``key``."""
    ok = not isinstance(value, bool) and isinstance(value, (int, np.integer, float)) and float(value).is_integer()
    if not ok or value < lo or (hi is not None and value > hi) or (odd and int(value) % 2 == 0):
        rng = f">= {lo}" if hi is None else f"in {lo}..{hi}"
        raise ValueError(f"{key} must be {'an odd' if odd else 'an'} integer {rng}, got {value!r}")
    return int(value)


def check_float(key: str, value, lo: float, strict: bool) -> float:
    """``value`` as a finite float > lo (strict) or >= lo, else a ValueError naming ``key``."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{key} must be a number, got {value!r}") from None
    if isinstance(value, bool) or not math.isfinite(v) or (v <= lo if strict else v < lo):
        raise ValueError(f"{key} must be a finite number {'>' if strict else '>='} {lo:g}, got {value!r}")
    return v


def check_optional_float(key: str, value, lo: float, strict: bool) -> float | None:
    """None, or ``check_float``."""
    return None if value is None else check_float(key, value, lo, strict)


def check_choice(key: str, value, choices: Iterable[str]) -> str:
    """``value`` when it is one of ``choices``, else a ValueError naming ``key`` and listing them."""
    choices = tuple(choices)
    if not isinstance(value, str) or value not in choices:
        raise ValueError(f"{key} must be one of {', '.join(choices)}, got {value!r}")
    return value
