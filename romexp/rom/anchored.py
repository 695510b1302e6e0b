"""Flow models anchored on a forecast: the forecast plus a reduced model of its error.

    wind(x, t) = f(x, t) + ebar(x) + sum_i a_i(t) phi_i(x)
f the forecast carried by the data (``romexp.data.contract``: ``forecast_u``, ...), ebar and
phi_i the mean and POD modes of the forecast ERROR e = truth - forecast over the training
spans, and the a_i dynamics any data-driven flow model fitted on ``error_dataset(train)``
(``error_model``: damped persistence / AR(1), persistence, OpInf, DMD, ...). The error
dataset is segmented at every forecast issue, so no snapshot pair or derivative crosses a
forecast reset. ``error_model=None`` is the forecast alone (no modes, ebar = 0): the baseline.

The model's ``basis_`` is the ERROR basis and its state ``a`` the error coefficients, so the
estimators are unchanged (they estimate the error); ``anchored = True`` tells the closed loop
to measure the error (measurement - forecast) and to plan on ``planning_basis(test)``
(``romexp.rom.planning_basis``: forecast modes of the test span + the error modes).

Statistics for the Kalman filters (after ``fit``):
    coeff_cov_ (r, r) m2 s-2: covariance of the training error coefficients (P0);
    residual_cov(dt) (r, r) m2 s-2: covariance of the one-step residual a_{k+1} - f_d(a_k)
        over the training step dt_train inside segments, scaled by dt / dt_train (a random
        walk between samples) for another step dt (process noise Q).
(Computed here by ``_coefficient_statistics``.) With an error model on STATIONARY modes
(``error_model.modes = 'stationary'``, ``romexp.rom.stationary``: Karhunen-Loeve modes of the
pooled stationary error covariance) both come from that covariance instead of the in-sample
coefficients, which overstate a new episode's variance when the episodes are few:
    coeff_cov_ = diag(lambda_i)                  (the KL eigenvalues: Phi^T W C W Phi),
    residual_cov(dt) = diag(lambda_i (1 - exp(-2 dt / tau_i)))
the exact one-step noise of the per-mode Ornstein-Uhlenbeck process a_i relaxing with tau_i
and stationary variance lambda_i, so that P stays at lambda_i without measurements (a mode of
tau_i = inf keeps the training residual's dt / dt_train scaling).
``error_scales_`` (any model with error modes): the squared-exponential length, altitude and
time scales and the rms of the training error (``romexp.rom.stationary.correlation_scales``),
from which the GP correction takes its hyperparameters.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import xarray as xr

from romexp.data.contract import (
    error_dataset,
    forecast_components,
    require_forecast,
    segments,
    stack_velocity,
    validate_dataset,
)
from romexp.data.grid import Grid
from romexp.rom.basis import ModalBasis
from romexp.rom.dmd import sampling_step, snapshot_pairs
from romexp.rom.planning_basis import PlanningBasis, build_planning_basis
from romexp.rom.pod import dataset_component_weights
from romexp.rom.stationary import correlation_scales, estimate_covariance

MISSING_FORECAST = (
    "an anchored flow model (flow_model=forecast*) needs a forecast paired with the truth: "
    "set data.forecast=true (navier_stokes) or data.forecast_paths (era5), or choose a "
    "flow model that is not anchored"
)


def _coefficient_statistics(model, coeffs: np.ndarray, segs, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(cov of the coefficients (r, r), cov of the one-step residuals over dt (r, r)), m2 s-2."""
    r = coeffs.shape[1]
    if r == 0:
        return np.zeros((0, 0)), np.zeros((0, 0))
    cov = np.atleast_2d(np.cov(coeffs, rowvar=False, bias=True))
    X, Y = snapshot_pairs(coeffs, segs)
    pred = np.array([model.step(x, dt) for x in X])
    res = Y - pred
    rcov = np.atleast_2d(res.T @ res / max(res.shape[0], 1))
    return cov, 0.5 * (rcov + rcov.T)


class ForecastAnchored:
    """The forecast plus an error model (module docstring); a ``FlowModel`` with ``anchored = True``.

    error_model: a fitted-on-demand flow model (nested ``_target_`` in the config) of the
        forecast error, or None for the forecast alone (zero modes, ebar = 0).
    planning_tol_mps: max-norm tolerance (m/s) to which the planning basis reproduces the
        test span's forecast at every grid point and snapshot (``romexp.rom.planning_basis``).
    """

    anchored = True

    def __init__(self, error_model: Any = None, planning_tol_mps: float = 1e-3):
        if error_model is not None and not callable(getattr(error_model, "fit", None)):
            raise ValueError(
                f"flow_model.error_model={error_model!r}: must be a flow model (a config "
                "with _target_, e.g. romexp.rom.ar1.DampedPersistence) or null"
            )
        if (
            isinstance(planning_tol_mps, bool)
            or not isinstance(planning_tol_mps, (int, float))
            or not planning_tol_mps > 0
        ):
            raise ValueError(f"flow_model.planning_tol_mps={planning_tol_mps!r}: must be a number > 0 (m/s)")
        self.error_model = error_model
        self.planning_tol_mps = float(planning_tol_mps)

    # ------------------------------------------------------------------ fit
    def fit(self, train: xr.Dataset) -> ForecastAnchored:
        require_forecast(train, "training dataset", MISSING_FORECAST)
        err = validate_dataset(error_dataset(train), name="forecast error of the training dataset")
        if self.error_model is None:
            comps = forecast_components(train)
            grid = Grid.from_dataset(train)
            self.basis_ = ModalBasis(
                grid=grid,
                components=comps,
                component_weights=dataset_component_weights(train, comps),
                mean=np.zeros((len(comps), *grid.shape)),
                modes=np.zeros((0, len(comps), *grid.shape)),
                energies=np.zeros(0),
                spectrum=None,
            )
        else:
            self.error_model.fit(err)
            self.basis_ = self.error_model.basis_
        coeffs = self.basis_.project(stack_velocity(err, self.basis_.components))
        segs = segments(err)
        t = np.asarray(err["time"].values, float)
        self.train_dt_ = sampling_step(t, segs) if any(s.stop - s.start >= 2 for s in segs) else float("nan")
        self.train_coeffs_ = coeffs
        self.coeff_cov_, self._residual_cov = _coefficient_statistics(self, coeffs, segs, self.train_dt_)
        self.stationary_ = getattr(self.error_model, "error_covariance_", None) is not None
        if self.stationary_:
            self.coeff_cov_ = np.diag(np.asarray(self.basis_.energies, float))
        self.error_scales_ = None
        if self.basis_.n_modes:
            try:
                cov = (
                    self.error_model.error_covariance_
                    if self.stationary_
                    else estimate_covariance(
                        stack_velocity(err, self.basis_.components) - self.basis_.mean, self.basis_.grid, segs, t
                    )
                )
                self.error_scales_ = correlation_scales(cov, self.basis_.grid, len(self.basis_.components))
            except (ValueError, RuntimeError):  # a non-uniform grid, a correlogram the fit cannot follow
                self.error_scales_ = None
        return self

    def residual_cov(self, dt: float) -> np.ndarray:
        """Process noise over ``dt`` (s): the training one-step residual covariance times dt / dt_train,
        or with stationary modes the Ornstein-Uhlenbeck noise (module docstring)."""
        Q = self._residual_cov * (float(dt) / self.train_dt_)
        if not getattr(self, "stationary_", False):
            return Q
        tau = np.asarray(self.error_model.tau_, float)
        lam = np.asarray(self.basis_.energies, float)
        fin = np.isfinite(tau)
        q = np.where(fin, lam * (1.0 - np.exp(-2.0 * float(dt) / np.where(fin, tau, 1.0))), np.diag(Q))
        return np.diag(q)

    def planning_basis(self, test: xr.Dataset) -> PlanningBasis:
        """Forecast modes of ``test`` + the error modes (``romexp.rom.planning_basis``)."""
        return build_planning_basis(test, self.basis_, self.planning_tol_mps)

    # ------------------------------------------------------------------ dynamics (the error model's)
    @property
    def n_blowups_(self) -> int:
        return int(getattr(self.error_model, "n_blowups_", 0))

    def rhs(self, a: np.ndarray) -> np.ndarray:
        return self.error_model.rhs(a) if self.error_model is not None else np.zeros(0)

    def rhs_jacobian(self, a: np.ndarray) -> np.ndarray:
        return self.error_model.rhs_jacobian(a) if self.error_model is not None else np.zeros((0, 0))

    def step(self, a: np.ndarray, dt: float) -> np.ndarray:
        return self.error_model.step(a, dt) if self.error_model is not None else np.zeros(0)

    def step_jacobian(self, a: np.ndarray, dt: float) -> np.ndarray:
        return self.error_model.step_jacobian(a, dt) if self.error_model is not None else np.zeros((0, 0))

    def step_with_jacobian(self, a: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        m = self.error_model
        if m is None:
            return np.zeros(0), np.zeros((0, 0))
        if hasattr(m, "step_with_jacobian"):
            return m.step_with_jacobian(a, dt)
        return m.step(a, dt), m.step_jacobian(a, dt)

    def forecast(self, a0: np.ndarray, dt: float, n: int) -> np.ndarray:
        if self.error_model is None:
            return np.zeros((n + 1, 0))
        return self.error_model.forecast(a0, dt, n)
