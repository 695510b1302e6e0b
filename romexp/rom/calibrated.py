"""Calibrated POD–Galerkin: Galerkin operators corrected by least squares against the data.

The Galerkin projection (``romexp.rom.galerkin``) is exact only for data that obey the
modelled Navier–Stokes equations on a closed domain; real data (ERA5 boxes with open
boundaries, unresolved scales, a guessed eddy viscosity) make its operators biased, and
the truncation to r modes drops the energy transfer to the discarded modes. Calibration
keeps the Galerkin operators (b_G, L_G, Q_G) as the prior and corrects them toward the
observed coefficient dynamics:

    minimize  (1/m) || Adot - (b + L a + Q(a, a)) ||^2  +  gamma * sum_j s_j^2 || O_j - O_G,j ||^2

over the projected training coefficients and their time derivatives (inside segments only,
``romexp.rom.derivatives``), with the non-redundant quadratic terms a_i a_j (i <= j) as
regressors and the dimensionless, column-normalized Tikhonov weight gamma of
``romexp.rom.regression`` (s_j = RMS of regressor j). gamma -> inf gives the Galerkin model,
gamma -> 0 plain operator inference; in between, the combinations of operator entries the
data determine well (normalized singular values^2 >> gamma) follow the data, the rest stay
physical. For every gamma the data misfit is no larger than the Galerkin model's (the
objective at the optimum is at most its value at the prior, where the penalty is 0).

``gamma`` may be one number or a grid; with a grid the value is chosen by forecasts over
the held-out end of each segment exactly as ``OpInf`` chooses its regularizer (smallest
relative RMS forecast error among bounded forecasts), then the model is refitted on all
data. ``inf`` in the grid adds the uncorrected Galerkin model as a candidate.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import xarray as xr

from romexp.data.contract import segments as dataset_segments
from romexp.rom.derivatives import time_derivatives
from romexp.rom.galerkin import PODGalerkin
from romexp.rom.params import check_grid, check_holdout
from romexp.rom.regression import OperatorRegression, rhs_residual
from romexp.rom.selection import select_regularizer

DEFAULT_GAMMAS: tuple[float, ...] = tuple(10.0**k for k in range(-6, 3))
"""1e-6 ... 100: from data-dominated (near operator inference) to near-Galerkin."""


class CalibratedGalerkin(PODGalerkin):
    """POD–Galerkin operators corrected by Tikhonov-regularized least squares (module doc).

    n_modes, energy, viscosity_m2ps: as ``PODGalerkin`` (the prior's basis and viscosity).
    gamma: dimensionless weight of the pull toward the Galerkin operators, one number >= 0
        or a grid (chosen on held-out forecasts; ``inf`` = pure Galerkin as a candidate).
    holdout_frac: end fraction of each segment held out to choose gamma from a grid.
    max_substep_s, bound_factor: RK4 substep and blow-up bound of ``QuadraticROM``.

    After ``fit``: as ``PODGalerkin`` plus ``gamma_``, ``validation_errors_`` (empty for a
    single gamma), ``validation_``, ``b_galerkin_``, ``L_galerkin_``, ``Q_galerkin_``,
    ``train_residual_`` and ``galerkin_residual_`` (relative RMS RHS residuals of the
    calibrated and of the Galerkin model against the training time derivatives).
    """

    def __init__(
        self,
        n_modes: int | None = 10,
        energy: float | None = None,
        viscosity_m2ps=None,
        gamma: float | Sequence[float] = DEFAULT_GAMMAS,
        holdout_frac: float = 0.2,
        max_substep_s: float = 600.0,
        bound_factor: float = 3.0,
    ):
        # the parent validates the truncation, viscosity and integration settings
        super().__init__(
            n_modes=n_modes,
            energy=energy,
            viscosity_m2ps=viscosity_m2ps,
            max_substep_s=max_substep_s,
            bound_factor=bound_factor,
        )
        self.gamma = check_grid(gamma, "gamma", allow_inf=True)
        self.holdout_frac = check_holdout(holdout_frac)

    def fit(self, train: xr.Dataset) -> CalibratedGalerkin:
        super().fit(train)  # basis_, Galerkin b_, L_, Q_, train_coeffs_
        prior = (self.b_.copy(), self.L_.copy(), self.Q_.copy())
        self.b_galerkin_, self.L_galerkin_, self.Q_galerkin_ = prior
        coeffs = self.train_coeffs_
        t = np.asarray(train["time"].values, dtype=float)
        segs = dataset_segments(train)
        if len(self.gamma) > 1:
            sel = select_regularizer(
                coeffs,
                t,
                segs,
                self.gamma,
                self.holdout_frac,
                prior=prior,
                max_substep_s=self.max_substep_s,
                bound_factor=self.bound_factor,
            )
            self.gamma_, self.validation_errors_, self.validation_ = sel.best, sel.errors, sel.validation
        else:
            self.gamma_, self.validation_errors_, self.validation_ = self.gamma[0], {}, "none"
        a_s, adot_s = time_derivatives(coeffs, t, segs)
        self.b_, self.L_, self.Q_ = OperatorRegression(a_s, adot_s, prior).solve(self.gamma_)
        self.train_residual_ = rhs_residual(self.b_, self.L_, self.Q_, a_s, adot_s)
        self.galerkin_residual_ = rhs_residual(*prior, a_s, adot_s)
        self._set_bound(coeffs)
        self._fit_statistics(train)
        return self
