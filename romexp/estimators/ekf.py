"""Discrete extended Kalman filter on the modal coefficients (filterpy).

    predict:  a_{k|k-1} = f_d(a_{k-1|k-1}),   P_{k|k-1} = A P A^T + Q,   A = df_d/da
    update:   K = P C^T (C P C^T + R)^-1,  a_{k|k} = a_{k|k-1} + K (y_k - C_k a_{k|k-1}),
              P_{k|k} = (I - K C) P (I - K C)^T + K R K^T   (Joseph form, filterpy)
f_d is the flow model's RK4 map over dt and A its exact Jacobian; C_k (time-varying: the
agent is a mobile sensor) comes with each observation. P0, Q and R: ``romexp.estimators.noise``
(``covariance``: the model's training error statistics, full matrices, when it has them).

Measurement size. filterpy sizes its measurement buffers (z, R, K) from ``dim_z`` at
construction; the number of rows of C_k may change between steps (sensors in or out, the
agent as a sensor), so before each update the filter's ``dim_z`` and ``R`` are set to the
current observation's (2p rows) and the full R matrix is passed; filterpy's update then
recomputes S, K and y with those shapes.
"""

from __future__ import annotations

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter

from romexp.estimators.noise import check_covariance_option, filter_covariances, measurement_noise, representation_std
from romexp.interfaces import FlowModel, Observation


class _ModelEKF(ExtendedKalmanFilter):
    """filterpy's EKF with the state prediction done by the nonlinear discrete map."""

    x: np.ndarray  # (dim_x, 1) state, set by filterpy's constructor

    def __init__(self, model: FlowModel, dt: float, dim_x: int, dim_z: int):
        super().__init__(dim_x=dim_x, dim_z=dim_z)
        self.model, self.dt = model, dt

    def set_measurement_size(self, R: np.ndarray) -> None:
        self.dim_z = R.shape[0]
        self.R = R
        self.z = np.zeros((self.dim_z, 1))

    def predict_x(self, u=0):
        a = self.x[:, 0]
        if hasattr(self.model, "step_with_jacobian"):
            a_next, self.F = self.model.step_with_jacobian(a, self.dt)
        else:
            self.F = self.model.step_jacobian(a, self.dt)
            a_next = self.model.step(a, self.dt)
        self.x = a_next[:, None]


class EKFEstimator:
    """EKF on the coefficients.

    covariance: 'auto' (the model's ``coeff_cov_`` / ``residual_cov(dt)`` when it has them,
        else diagonal), 'model' (required) or 'diagonal' (``romexp.estimators.noise``).
    process_std_frac: Q of the diagonal option (fraction of each mode's RMS amplitude per hour).
    process_scale: multiplies the model's residual covariance (model option).
    representation_std_mps: unresolved wind at a sensor (m/s); None = from the discarded energy.
    initial_std_frac: P0 = initial_std_frac^2 * (coeff_cov_ or the loop's diag(energies)).
    """

    uses_truth = False

    def __init__(
        self,
        process_std_frac: float = 0.3,
        representation_std_mps: float | None = None,
        initial_std_frac: float = 1.0,
        covariance: str = "auto",
        process_scale: float = 1.0,
    ):
        self.process_std_frac = process_std_frac
        self.representation_std_mps = representation_std_mps
        self.initial_std_frac = initial_std_frac
        self.covariance = check_covariance_option(covariance)
        self.process_scale = process_scale
        for name in ("process_std_frac", "initial_std_frac", "process_scale"):
            if not getattr(self, name) > 0:
                raise ValueError(f"estimator.{name}={getattr(self, name)!r}: must be > 0")
        if representation_std_mps is not None and representation_std_mps < 0:
            raise ValueError(
                f"estimator.representation_std_mps={representation_std_mps!r}: must be >= 0 or null (auto)"
            )

    def reset(self, model: FlowModel, a0: np.ndarray, P0: np.ndarray, dt: float) -> None:
        r = np.size(a0)
        self.model_, self.dt_ = model, dt
        P, Q, self.covariance_source_ = filter_covariances(
            model, P0, dt, self.covariance, self.initial_std_frac, self.process_std_frac, self.process_scale
        )
        self.filter_ = _ModelEKF(model, dt, r, dim_z=1)
        self.filter_.x = np.asarray(a0, float).reshape(r, 1).copy()
        self.filter_.P = P
        self.filter_.Q = Q
        self.rep_std_ = (
            representation_std(model.basis_)
            if self.representation_std_mps is None
            else float(self.representation_std_mps)
        )
        self.first_ = True

    def step(self, obs: Observation) -> np.ndarray:
        f = self.filter_
        if not self.first_:
            f.predict()
        self.first_ = False
        C = obs.C
        if C.shape[0] == 0:  # nothing measured: the prediction stands
            return f.x[:, 0].copy()
        R = measurement_noise(C.shape[0], obs.noise_std, self.rep_std_)
        f.set_measurement_size(R)
        f.update(obs.y.reshape(-1, 1), lambda x: C, lambda x: C @ x, R=R)
        return f.x[:, 0].copy()

    @property
    def covariance_(self) -> np.ndarray:
        """The current error covariance P (r, r), m2 s-2."""
        return self.filter_.P
