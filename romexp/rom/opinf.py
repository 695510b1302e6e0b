"""Operator inference: b, L, Q fitted to projected snapshots and their time derivatives.

Model (``romexp.rom.quadratic``): da/dt = b + L a + Q(a, a), fitted by the column-normalised
Tikhonov regression of ``romexp.rom.regression`` on the projected training coefficients and
their time derivatives (``romexp.rom.derivatives``, inside each contiguous segment only), with
the regularizer chosen by held-out forecasts (``romexp.rom.selection``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import xarray as xr

from romexp.data.contract import segments as dataset_segments
from romexp.data.contract import stack_velocity
from romexp.rom.derivatives import time_derivatives
from romexp.rom.params import check_grid, check_holdout, check_integration, check_truncation
from romexp.rom.pod import pod_from_dataset
from romexp.rom.quadratic import QuadraticROM
from romexp.rom.regression import fit_operators, rhs_residual
from romexp.rom.selection import select_regularizer

DEFAULT_REGULARIZERS: tuple[float, ...] = tuple(10.0**k for k in range(-9, 3))
"""1e-9 ... 100: from (almost) plain least squares to operators shrunk almost to 0 (near
persistence, which is always bounded: the grid's safe end when the data are too few)."""


def projected_training_data(train: xr.Dataset, n_modes, energy):
    """(basis, coefficients (n, r), times (n,) in s, segment slices) of a training dataset."""
    basis = pod_from_dataset(train, n_modes=n_modes, energy=energy)
    coeffs = basis.project(stack_velocity(train, basis.components))
    t = np.asarray(train["time"].values, dtype=float)
    return basis, coeffs, t, dataset_segments(train)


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

    def __init__(
        self,
        n_modes: int | None = 10,
        energy: float | None = None,
        regularizers: Sequence[float] = DEFAULT_REGULARIZERS,
        holdout_frac: float = 0.2,
        max_substep_s: float = 600.0,
        bound_factor: float = 3.0,
    ):
        check_truncation(n_modes, energy)
        self.n_modes_requested = n_modes
        self.energy = energy
        self.regularizers = check_grid(regularizers, "regularizers")
        self.holdout_frac = check_holdout(holdout_frac)
        self.max_substep_s, self.bound_factor = check_integration(max_substep_s, bound_factor)

    def fit(self, train: xr.Dataset) -> OpInf:
        self.basis_, coeffs, t, segs = projected_training_data(train, self.n_modes_requested, self.energy)
        sel = select_regularizer(
            coeffs,
            t,
            segs,
            self.regularizers,
            self.holdout_frac,
            max_substep_s=self.max_substep_s,
            bound_factor=self.bound_factor,
        )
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
