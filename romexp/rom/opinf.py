"""Operator inference: b, L, Q fitted to projected snapshots and their time derivatives.

Model (``romexp.rom.quadratic``): da/dt = b + L a + Q(a, a). The projected training
coefficients a_k (m/s) and their time derivatives (``romexp.rom.derivatives``, inside each
contiguous segment only) give the regression

    minimize_O  (1/m) || D O^T - Adot ||^2  +  reg * sum_j s_j^2 || O_j - P_j ||^2

with data matrix D = [1, a_i, a_i a_j (i <= j)] (m, 1 + r + r(r+1)/2), the operators
O = [b, L, H] stacked by output mode (H the non-redundant quadratic coefficients), a prior
P (zero for plain operator inference, the Galerkin operators for ``romexp.rom.calibrated``)
and s_j the root mean square of column j of D. Weighting the Tikhonov term with s_j^2 makes
``reg`` dimensionless and independent of the units and amplitudes of the coefficients: in
the column-normalized problem the normal matrix has unit diagonal, and ``reg`` is the
(relative) eigenvalue level below which the data no longer determine a combination of
operator entries and the prior takes over. The non-redundant coefficient of a_i a_j (i < j)
is split evenly onto Q[k, i, j] and Q[k, j, i]: the returned Q is symmetric in (i, j).

The solution for every regularizer comes from one SVD of the normalized data matrix, so a
grid of regularizers costs one decomposition.

Choice of the regularizer (``OpInf``). The last ``holdout_frac`` of every segment (long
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

import numbers
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import xarray as xr

from romexp.data.contract import segments as dataset_segments
from romexp.data.contract import stack_velocity
from romexp.rom.derivatives import time_derivatives
from romexp.rom.pod import pod_from_dataset
from romexp.rom.quadratic import QuadraticROM

DEFAULT_REGULARIZERS: tuple[float, ...] = tuple(10.0**k for k in range(-9, 3))
"""1e-9 ... 100: from (almost) plain least squares to operators shrunk almost to 0 (near
persistence, which is always bounded: the grid's safe end when the data are too few)."""


# ---------------------------------------------------------------------------------------------
# quadratic layout
# ---------------------------------------------------------------------------------------------
def quadratic_pairs(r: int) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (i, j), i <= j, of the r(r+1)/2 non-redundant quadratic terms (row-major)."""
    return np.triu_indices(r)


def quadratic_features(a: np.ndarray) -> np.ndarray:
    """a_i a_j for i <= j of coefficients (..., r): (..., r(r+1)/2)."""
    a = np.asarray(a, dtype=float)
    i, j = quadratic_pairs(a.shape[-1])
    return a[..., i] * a[..., j]


def pack_quadratic(Q: np.ndarray) -> np.ndarray:
    """Non-redundant coefficients H (r, r(r+1)/2) of Q (r, r, r): Q(a, a) = H @ quadratic_features(a)."""
    Q = np.asarray(Q, dtype=float)
    r = Q.shape[0]
    i, j = quadratic_pairs(r)
    return np.where(i == j, Q[:, i, j], Q[:, i, j] + Q[:, j, i])


def unpack_quadratic(H: np.ndarray, r: int) -> np.ndarray:
    """The Q (r, r, r), symmetric in its last two axes, of non-redundant coefficients H."""
    H = np.asarray(H, dtype=float)
    i, j = quadratic_pairs(r)
    if H.shape != (r, i.size):
        raise ValueError(f"H has shape {H.shape}; expected ({r}, {i.size}) for r={r}")
    Q = np.zeros((r, r, r))
    half = np.where(i == j, 1.0, 0.5) * H
    Q[:, i, j] = half
    Q[:, j, i] = half
    return Q


def data_matrix(a: np.ndarray, quadratic: bool = True, affine: bool = True) -> np.ndarray:
    """Regression matrix [1, a, a_i a_j (i <= j)] of coefficient samples (m, r)."""
    a = np.atleast_2d(np.asarray(a, dtype=float))
    cols = []
    if affine:
        cols.append(np.ones((a.shape[0], 1)))
    cols.append(a)
    if quadratic:
        cols.append(quadratic_features(a))
    return np.concatenate(cols, axis=1)


# ---------------------------------------------------------------------------------------------
# the regression
# ---------------------------------------------------------------------------------------------
def _check_reg(reg, name: str = "reg") -> float:
    if isinstance(reg, bool) or not isinstance(reg, numbers.Real):
        raise ValueError(f"{name}={reg!r} must be a number >= 0 (relative Tikhonov weight)")
    reg = float(reg)
    if np.isnan(reg) or reg < 0:
        raise ValueError(f"{name}={reg} must be >= 0 (relative Tikhonov weight)")
    return reg


class OperatorRegression:
    """The Tikhonov-regularized regression of the module doc for one data set, any regularizer.

    ``a``, ``adot`` (m, r): coefficient samples and their time derivatives. ``prior``:
    (b, L, Q) to regularize toward (default zeros; Q in any layout with the same quadratic
    form). ``solve(reg)`` -> (b, L, Q); reg = inf returns the prior (Q symmetrized).
    """

    def __init__(self, a: np.ndarray, adot: np.ndarray, prior=None, quadratic: bool = True,
                 affine: bool = True):
        a = np.atleast_2d(np.asarray(a, dtype=float))
        adot = np.atleast_2d(np.asarray(adot, dtype=float))
        if a.ndim != 2 or adot.shape != a.shape:
            raise ValueError(f"a {a.shape} and adot {adot.shape} must both have shape (m, r)")
        if a.shape[0] < 1:
            raise ValueError("no samples to fit the operators to (every segment shorter than 3 samples?)")
        if not (np.all(np.isfinite(a)) and np.all(np.isfinite(adot))):
            raise ValueError("a and adot must be finite")
        self.r = r = a.shape[1]
        self.quadratic, self.affine = bool(quadratic), bool(affine)
        D = data_matrix(a, quadratic, affine)
        m, p = D.shape
        s = np.sqrt(np.mean(D**2, axis=0))
        s[s == 0] = 1.0
        self.scale = s
        if prior is None:
            P = np.zeros((r, p))
        else:
            b0, L0, Q0 = (np.asarray(x, dtype=float) for x in prior)
            if b0.shape != (r,) or L0.shape != (r, r) or (quadratic and Q0.shape != (r, r, r)):
                raise ValueError(f"prior (b, L, Q) has shapes {b0.shape}, {L0.shape}, {Q0.shape}; "
                                 f"expected ({r},), ({r}, {r}), ({r}, {r}, {r})")
            blocks = ([b0[:, None]] if affine else []) + [L0] + ([pack_quadratic(Q0)] if quadratic else [])
            P = np.concatenate(blocks, axis=1)
        self.prior = P                                    # (r, p), unscaled
        M = D / s / np.sqrt(m)                            # normalized, unit mean-square columns
        Pn = P * s                                        # prior of the normalized unknowns
        Y = adot / np.sqrt(m) - M @ Pn.T                  # residual target of the deviation
        U, sig, Vt = np.linalg.svd(M, full_matrices=False)
        self._sig, self._Vt, self._UtY = sig, Vt, U.T @ Y
        self._Pn = Pn
        self.rcond = max(m, p) * np.finfo(float).eps

    @property
    def singular_values(self) -> np.ndarray:
        """Singular values of the normalized data matrix (their squares compare with ``reg``)."""
        return self._sig

    def solve(self, reg: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        reg = _check_reg(reg)
        if np.isinf(reg):
            On = self._Pn.T
        else:
            sig = self._sig
            if reg == 0.0:
                keep = sig > self.rcond * (sig[0] if sig.size else 0.0)
                f = np.where(keep, 1.0 / np.where(keep, sig, 1.0), 0.0)
            else:
                f = sig / (sig**2 + reg)
            On = self._Pn.T + self._Vt.T @ (f[:, None] * self._UtY)      # (p, r)
        O = (On / self.scale[:, None]).T                                    # (r, p) unscaled
        return self.unstack(O)

    def unstack(self, O: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        r = self.r
        k = 0
        b = np.zeros(r)
        if self.affine:
            b = O[:, 0].copy()
            k = 1
        L = O[:, k:k + r].copy()
        if self.quadratic:
            Q = unpack_quadratic(O[:, k + r:], r)
        else:
            Q = np.zeros((r, r, r))
        return b, L, Q


def fit_operators(a: np.ndarray, adot: np.ndarray, reg: float = 0.0, prior=None,
                  quadratic: bool = True, affine: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(b, L, Q) minimizing (1/m)|D O^T - adot|^2 + reg sum_j s_j^2 |O_j - prior_j|^2 (module doc).

    ``a``, ``adot`` (m, r) are coefficient samples and their time derivatives (e.g. from
    ``romexp.rom.derivatives.time_derivatives``); ``reg`` >= 0 is dimensionless (0 = least
    squares, minimum-norm deviation from the prior when underdetermined; inf = the prior).
    ``prior`` = (b, L, Q), default zeros. ``quadratic=False`` fits b, L only (Q = 0),
    ``affine=False`` fits L, Q only (b = 0). Q is returned symmetric in (i, j).
    """
    return OperatorRegression(a, adot, prior, quadratic, affine).solve(reg)


def rhs_residual(b: np.ndarray, L: np.ndarray, Q: np.ndarray, a: np.ndarray, adot: np.ndarray) -> float:
    """Relative RMS residual |adot - (b + L a + Q(a, a))| / |adot| over samples (m, r)."""
    a = np.atleast_2d(a)
    pred = b + a @ L.T + np.einsum("kij,mi,mj->mk", Q, a, a)
    return float(np.linalg.norm(np.asarray(adot) - pred) / max(np.linalg.norm(adot), 1e-300))


# ---------------------------------------------------------------------------------------------
# hold-out validation
# ---------------------------------------------------------------------------------------------
def holdout_split(segs: Sequence[slice], holdout_frac: float, min_train: int = 3,
                  min_holdout: int = 2) -> tuple[list[slice], list[slice]]:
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


def forecast_error(b, L, Q, coeffs: np.ndarray, t: np.ndarray, parts: Sequence[slice],
                   bound_coeffs: np.ndarray, max_substep_s: float = 600.0,
                   bound_factor: float = 3.0, min_steps: int = 0) -> float:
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


def select_regularizer(coeffs: np.ndarray, t: np.ndarray, segs: Sequence[slice],
                       regularizers: Sequence[float], holdout_frac: float, prior=None,
                       max_substep_s: float = 600.0, bound_factor: float = 3.0,
                       quadratic: bool = True) -> Selection:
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
    horizon = max(s.stop - s.start for s in segs) - 1        # bounded over a whole segment
    errors = {}
    for reg in regs:
        ops = reg_problem.solve(reg)
        errors[reg] = forecast_error(*ops, coeffs, t, hold, coeffs[idx], max_substep_s, bound_factor,
                                     min_steps=horizon)
    finite = [r for r in regs if np.isfinite(errors[r])]
    if not finite:
        warnings.warn(f"no regularizer of {regs} gives bounded validation forecasts; "
                      f"using the largest, {regs[-1]}", RuntimeWarning, stacklevel=3)
        return Selection(regs[-1], errors, validation, False)
    best = min(errors[r] for r in finite)
    chosen = max(r for r in finite if errors[r] <= best * (1 + 1e-12))
    return Selection(chosen, errors, validation, True)


# ---------------------------------------------------------------------------------------------
# parameter checks shared by the data-driven models
# ---------------------------------------------------------------------------------------------
def check_truncation(n_modes, energy) -> None:
    if n_modes is not None and (isinstance(n_modes, bool) or not isinstance(n_modes, numbers.Integral)
                                or n_modes < 1):
        raise ValueError(f"n_modes={n_modes!r}: must be a positive integer or None (all modes)")
    if energy is not None and (isinstance(energy, bool) or not isinstance(energy, numbers.Real)
                               or not 0.0 < float(energy) <= 1.0):
        raise ValueError(f"energy={energy!r}: must be a number in (0, 1] (cumulative energy "
                         "fraction) or None")


def check_integration(max_substep_s, bound_factor) -> tuple[float, float]:
    for name, v in (("max_substep_s", max_substep_s), ("bound_factor", bound_factor)):
        if isinstance(v, bool) or not isinstance(v, numbers.Real) or not (np.isfinite(v) and v > 0):
            what = "seconds" if name == "max_substep_s" else "multiple of the largest training |a|"
            raise ValueError(f"{name}={v!r}: must be a finite number > 0 ({what})")
    return float(max_substep_s), float(bound_factor)


def check_holdout(holdout_frac) -> float:
    if isinstance(holdout_frac, bool) or not isinstance(holdout_frac, numbers.Real) \
            or not 0.0 <= float(holdout_frac) < 1.0:
        raise ValueError(f"holdout_frac={holdout_frac!r}: must be a number in [0, 1) (fraction of "
                         "each segment held out to choose the regularizer; 0 = validate in-sample)")
    return float(holdout_frac)


def check_grid(values, name: str, allow_inf: bool = False) -> tuple[float, ...]:
    if isinstance(values, numbers.Real) and not isinstance(values, bool):
        values = [values]
    try:
        vals = [v for v in values]
    except TypeError:
        raise ValueError(f"{name}={values!r}: must be a number or a non-empty list of numbers >= 0") from None
    if not vals:
        raise ValueError(f"{name}=[]: must hold at least one value >= 0")
    out = []
    for v in vals:
        if isinstance(v, bool) or not isinstance(v, numbers.Real) or np.isnan(v) or v < 0 \
                or (np.isinf(v) and not allow_inf):
            allowed = "numbers >= 0 (inf allowed)" if allow_inf else "finite numbers >= 0"
            raise ValueError(f"{name}={vals!r}: every value must be one of {allowed}; got {v!r}")
        out.append(float(v))
    return tuple(out)


def projected_training_data(train: xr.Dataset, n_modes, energy):
    """(basis, coefficients (n, r), times (n,) in s, segment slices) of a training dataset."""
    basis = pod_from_dataset(train, n_modes=n_modes, energy=energy)
    coeffs = basis.project(stack_velocity(train, basis.components))
    t = np.asarray(train["time"].values, dtype=float)
    return basis, coeffs, t, dataset_segments(train)


# ---------------------------------------------------------------------------------------------
# the flow model
# ---------------------------------------------------------------------------------------------
class OpInf(QuadraticROM):
    """POD basis of the training snapshots and quadratic operators inferred from them.

    n_modes, energy: POD truncation (``romexp.rom.pod.fit_pod``).
    regularizers: grid of dimensionless Tikhonov weights (module doc); the one whose
        held-out forecasts are most accurate (and bounded) is used. One value = no choice.
    holdout_frac: fraction at the end of each segment held out for that choice, in [0, 1).
    max_substep_s, bound_factor: RK4 substep and blow-up bound of ``QuadraticROM``.

    After ``fit``: ``basis_``, ``b_``, ``L_``, ``Q_``, ``train_coeffs_``, ``reg_``,
    ``validation_errors_`` ({reg: relative RMS forecast error, inf = unbounded}),
    ``validation_`` ('holdout' or 'in-sample'), ``train_residual_`` (relative RHS residual
    on all training derivatives).
    """

    def __init__(self, n_modes: int | None = 10, energy: float | None = None,
                 regularizers: Sequence[float] = DEFAULT_REGULARIZERS, holdout_frac: float = 0.2,
                 max_substep_s: float = 600.0, bound_factor: float = 3.0):
        check_truncation(n_modes, energy)
        self.n_modes_requested = n_modes
        self.energy = energy
        self.regularizers = check_grid(regularizers, "regularizers")
        self.holdout_frac = check_holdout(holdout_frac)
        self.max_substep_s, self.bound_factor = check_integration(max_substep_s, bound_factor)

    def fit(self, train: xr.Dataset) -> "OpInf":
        self.basis_, coeffs, t, segs = projected_training_data(train, self.n_modes_requested, self.energy)
        sel = select_regularizer(coeffs, t, segs, self.regularizers, self.holdout_frac,
                                 max_substep_s=self.max_substep_s, bound_factor=self.bound_factor)
        self.reg_ = sel.best
        self.validation_errors_ = sel.errors
        self.validation_ = sel.validation
        self.validation_bounded_ = sel.bounded
        a_s, adot_s = time_derivatives(coeffs, t, segs)
        self.b_, self.L_, self.Q_ = fit_operators(a_s, adot_s, self.reg_)
        self.train_residual_ = rhs_residual(self.b_, self.L_, self.Q_, a_s, adot_s)
        self.train_coeffs_ = coeffs
        self._set_bound(coeffs)
        self._fit_statistics(train)
        return self
