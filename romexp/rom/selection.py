"""Choice of the regularizer (``OpInf``). The last ``holdout_frac`` of every segment (long
enough to split: >= 3 samples left for the derivatives, >= 2 held out) is held out. For
each regularizer of the grid the operators are fitted on the rest, and the model forecasts
every held-out part from its first (true) state, stepping through its sample times. The
validation error is the relative RMS forecast error sqrt(sum |a_hat - a|^2 / sum |a|^2)
over the held-out samples. Each forecast is continued past its held-out part until it spans
as many steps as the longest segment; a forecast that leaves the blow-up bound of the
training coefficients (``QuadraticROM``'s guard) or is not finite anywhere on that horizon
counts as unbounded (error inf).
The regularizer with the smallest finite error is chosen (ties to the larger one); if none
is bounded, the largest regularizer is chosen and a warning is issued. The operators are
then refitted on all segments with it. When no segment is long enough to hold out a part,
the forecasts are validated over the training segments themselves (``validation_ ==
'in-sample'``).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from romexp.rom.derivatives import time_derivatives
from romexp.rom.quadratic import QuadraticROM
from romexp.rom.regression import OperatorRegression


def holdout_split(
    segs: Sequence[slice], holdout_frac: float, min_train: int = 3, min_holdout: int = 2
) -> tuple[list[slice], list[slice]]:
    """(training slices, held-out slices): the last ``holdout_frac`` of each long-enough segment.

    A segment of n samples holds out its last round(frac * n) samples (at least
    ``min_holdout``) when at least ``min_train`` remain; shorter segments are kept whole for
    training.
    """
    train, hold = [], []
    for s in segs:
        n = s.stop - s.start
        nh = max(int(round(holdout_frac * n)), min_holdout)
        if holdout_frac > 0 and n - nh >= min_train:
            train.append(slice(s.start, s.stop - nh))
            hold.append(slice(s.stop - nh, s.stop))
        else:
            train.append(s)
    return train, hold


class _Operators(QuadraticROM):
    """Given operators with the guard of the training coefficients (validation forecasts)."""

    def __init__(self, b, L, Q, coeffs, max_substep_s: float, bound_factor: float):
        self.b_, self.L_, self.Q_ = b, L, Q
        self.max_substep_s, self.bound_factor = float(max_substep_s), float(bound_factor)
        self._set_bound(coeffs)


def forecast_error(
    b,
    L,
    Q,
    coeffs: np.ndarray,
    t: np.ndarray,
    parts: Sequence[slice],
    bound_coeffs: np.ndarray,
    max_substep_s: float = 600.0,
    bound_factor: float = 3.0,
    min_steps: int = 0,
) -> float:
    """Relative RMS error of forecasts over each part of ``coeffs`` (n, r) from its first state.

    The forecast steps through the part's sample times ``t``. inf when a forecast is not
    finite or leaves the bound ``bound_factor * max |bound_coeffs|`` (the model's guard).
    ``min_steps``: each forecast is continued past the end of its part (at the part's last
    step) until it has made that many steps, and must stay bounded there too (no truth to
    compare with: a stability screen over a longer horizon than the held-out part).
    """
    model = _Operators(b, L, Q, bound_coeffs, max_substep_s, bound_factor)
    err = ref = 0.0
    with np.errstate(all="ignore"):
        for s in parts:
            a = coeffs[s]
            ts = t[s]
            x = a[0].copy()
            for i in range(1, a.shape[0]):
                x = model.step(x, float(ts[i] - ts[i - 1]))
                if model.n_blowups_:
                    return float("inf")
                err += float(np.sum((x - a[i]) ** 2))
                ref += float(np.sum(a[i] ** 2))
            if a.shape[0] >= 2:
                h = float(ts[-1] - ts[-2])
                for _ in range(a.shape[0] - 1, int(min_steps)):
                    x = model.step(x, h)
                    if model.n_blowups_:
                        return float("inf")
    if not np.isfinite(err):
        return float("inf")
    return float(np.sqrt(err / max(ref, 1e-300)))


@dataclass
class Selection:
    """Outcome of the regularizer choice."""

    best: float
    errors: dict
    validation: str
    bounded: bool


def select_regularizer(
    coeffs: np.ndarray,
    t: np.ndarray,
    segs: Sequence[slice],
    regularizers: Sequence[float],
    holdout_frac: float,
    prior=None,
    max_substep_s: float = 600.0,
    bound_factor: float = 3.0,
    quadratic: bool = True,
) -> Selection:
    """Choose the regularizer by forecasts over held-out data (module doc)."""
    regs = sorted(float(x) for x in regularizers)
    train, hold = holdout_split(segs, holdout_frac)
    validation = "holdout"
    if not hold:
        hold, validation = [s for s in train if s.stop - s.start >= 2], "in-sample"
    a_s, adot_s, idx = time_derivatives(coeffs, t, train, return_index=True)
    if a_s.shape[0] == 0:
        raise ValueError("no training segment has the 3 samples needed for time derivatives")
    reg_problem = OperatorRegression(a_s, adot_s, prior, quadratic=quadratic)
    horizon = max(s.stop - s.start for s in segs) - 1  # bounded over a whole segment
    errors = {}
    for reg in regs:
        ops = reg_problem.solve(reg)
        errors[reg] = forecast_error(*ops, coeffs, t, hold, coeffs[idx], max_substep_s, bound_factor, min_steps=horizon)
    finite = [r for r in regs if np.isfinite(errors[r])]
    if not finite:
        warnings.warn(
            f"no regularizer of {regs} gives bounded validation forecasts; using the largest, {regs[-1]}",
            RuntimeWarning,
            stacklevel=3,
        )
        return Selection(regs[-1], errors, validation, False)
    best = min(errors[r] for r in finite)
    chosen = max(r for r in finite if errors[r] <= best * (1 + 1e-12))
    return Selection(chosen, errors, validation, True)
