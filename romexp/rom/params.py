"""Parameter checks shared by the flow models' constructors (each names the key and the fix)."""

from __future__ import annotations

import numbers

import numpy as np


def check_truncation(n_modes, energy) -> None:
    if n_modes is not None and (isinstance(n_modes, bool) or not isinstance(n_modes, numbers.Integral) or n_modes < 1):
        raise ValueError(f"n_modes={n_modes!r}: must be a positive integer or None (all modes)")
    if energy is not None and (
        isinstance(energy, bool) or not isinstance(energy, numbers.Real) or not 0.0 < float(energy) <= 1.0
    ):
        raise ValueError(f"energy={energy!r}: must be a number in (0, 1] (cumulative energy fraction) or None")


def check_integration(max_substep_s, bound_factor) -> tuple[float, float]:
    for name, v in (("max_substep_s", max_substep_s), ("bound_factor", bound_factor)):
        if isinstance(v, bool) or not isinstance(v, numbers.Real) or not (np.isfinite(float(v)) and float(v) > 0):
            what = "seconds" if name == "max_substep_s" else "multiple of the largest training |a|"
            raise ValueError(f"{name}={v!r}: must be a finite number > 0 ({what})")
    return float(max_substep_s), float(bound_factor)


def check_holdout(holdout_frac) -> float:
    if (
        isinstance(holdout_frac, bool)
        or not isinstance(holdout_frac, numbers.Real)
        or not 0.0 <= float(holdout_frac) < 1.0
    ):
        raise ValueError(
            f"holdout_frac={holdout_frac!r}: must be a number in [0, 1) (fraction of "
            "each segment held out to choose the regularizer; 0 = validate in-sample)"
        )
    return float(holdout_frac)


def check_grid(values, name: str, allow_inf: bool = False) -> tuple[float, ...]:
    if isinstance(values, numbers.Real) and not isinstance(values, bool):
        values = [values]
    try:
        vals = list(values)
    except TypeError:
        raise ValueError(f"{name}={values!r}: must be a number or a non-empty list of numbers >= 0") from None
    if not vals:
        raise ValueError(f"{name}=[]: must hold at least one value >= 0")
    out = []
    for v in vals:
        if (
            isinstance(v, bool)
            or not isinstance(v, numbers.Real)
            or np.isnan(float(v))
            or float(v) < 0
            or (np.isinf(float(v)) and not allow_inf)
        ):
            allowed = "numbers >= 0 (inf allowed)" if allow_inf else "finite numbers >= 0"
            raise ValueError(f"{name}={vals!r}: every value must be one of {allowed}; got {v!r}")
        out.append(float(v))
    return tuple(out)
