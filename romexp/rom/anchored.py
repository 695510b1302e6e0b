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
(Computed here by ``_coefficient_statistics``; to be replaced by
``romexp.rom.statistics.coefficient_statistics`` once that module lands.)
"""

from __future__ import annotations

from typing import Any

import numpy as np
import xarray as xr

from romexp.data.contract import (error_dataset, forecast_components, require_forecast, segments,
                                  stack_velocity, validate_dataset)
from romexp.data.grid import Grid
from romexp.rom.basis import ModalBasis
from romexp.rom.dmd import sampling_step, snapshot_pairs
from romexp.rom.planning_basis import PlanningBasis, build_planning_basis
from romexp.rom.pod import dataset_component_weights

MISSING_FORECAST = ("an anchored flow model (flow_model=forecast*) needs a forecast paired with the truth: "
                    "set data.forecast=true (navier_stokes) or data.forecast_paths (era5), or choose a "
                    "flow model that is not anchored")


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
            raise ValueError(f"flow_model.error_model={error_model!r}: must be a flow model (a config "
                             "with _target_, e.g. romexp.rom.ar1.DampedPersistence) or null")
        if isinstance(planning_tol_mps, bool) or not isinstance(planning_tol_mps, (int, float)) \
                or not planning_tol_mps > 0:
            raise ValueError(f"flow_model.planning_tol_mps={planning_tol_mps!r}: must be a number > 0 (m/s)")
        self.error_model = error_model
        self.planning_tol_mps = float(planning_tol_mps)

    # ------------------------------------------------------------------ fit
    def fit(self, train: xr.Dataset) -> "ForecastAnchored":
        require_forecast(train, "training dataset", MISSING_FORECAST)
        err = validate_dataset(error_dataset(train), name="forecast error of the training dataset")
        if self.error_model is None:
            comps = forecast_components(train)
            grid = Grid.from_dataset(train)
            self.basis_ = ModalBasis(grid=grid, components=comps,
                                     component_weights=dataset_component_weights(train, comps),
                                     mean=np.zeros((len(comps), *grid.shape)),
                                     modes=np.zeros((0, len(comps), *grid.shape)), energies=np.zeros(0),
                                     spectrum=None)
        else:
            self.error_model.fit(err)
            self.basis_ = self.error_model.basis_
        coeffs = self.basis_.project(stack_velocity(err, self.basis_.components))
        segs = segments(err)
        t = np.asarray(err["time"].values, float)
        self.train_dt_ = sampling_step(t, segs) if any(s.stop - s.start >= 2 for s in segs) else float("nan")
        self.train_coeffs_ = coeffs
        self.coeff_cov_, self._residual_cov = _coefficient_statistics(self, coeffs, segs, self.train_dt_)
        return self

    def residual_cov(self, dt: float) -> np.ndarray:
        """Process noise over ``dt`` (s): the training one-step residual covariance times dt / dt_train."""
        return self._residual_cov * (float(dt) / self.train_dt_)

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
