"""Discrete extended Kalman filter on the modal coefficients (filterpy).

    predict:  a_{k|k-1} = f_d(a_{k-1|k-1}),   P_{k|k-1} = A P A^T + Q,   A = df_d/da
    update:   K = P C^T (C P C^T + R)^-1,  a_{k|k} = a_{k|k-1} + K (y_k - C_k a_{k|k-1}),
              P_{k|k} = (I - K C) P (I - K C)^T + K R K^T   (Joseph form, filterpy)
f_d is the flow model's RK4 map over dt and A its exact Jacobian; C_k (time-varying: the
agent is a mobile sensor) comes with each observation. Q, R: ``romexp.estimators.noise``.
"""

from __future__ import annotations

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter

from romexp.estimators.noise import measurement_noise, process_noise, representation_std
from romexp.interfaces import FlowModel, Observation


class _ModelEKF(ExtendedKalmanFilter):
    """filterpy's EKF with the state prediction done by the nonlinear discrete map."""

    def __init__(self, model: FlowModel, dt: float, dim_x: int):
        super().__init__(dim_x=dim_x, dim_z=1)
        self.model, self.dt = model, dt

    def predict_x(self, u=0):
        a = self.x[:, 0]
        if hasattr(self.model, "step_with_jacobian"):
            a_next, self.F = self.model.step_with_jacobian(a, self.dt)
        else:
            self.F = self.model.step_jacobian(a, self.dt)
            a_next = self.model.step(a, self.dt)
        self.x = a_next[:, None]


class EKFEstimator:
    """EKF on the coefficients; ``process_std_frac`` and ``representation_std_mps`` set Q and R."""

    uses_truth = False

    def __init__(self, process_std_frac: float = 0.3, representation_std_mps: float | None = None,
                 initial_std_frac: float = 1.0):
        self.process_std_frac = process_std_frac
        self.representation_std_mps = representation_std_mps
        self.initial_std_frac = initial_std_frac
        for name in ("process_std_frac", "initial_std_frac"):
            if not getattr(self, name) > 0:
                raise ValueError(f"estimator.{name}={getattr(self, name)!r}: must be > 0")
        if representation_std_mps is not None and representation_std_mps < 0:
            raise ValueError(f"estimator.representation_std_mps={representation_std_mps!r}: must be >= 0 or null (auto)")

    def reset(self, model: FlowModel, a0: np.ndarray, P0: np.ndarray, dt: float) -> None:
        r = np.size(a0)
        self.model_, self.dt_ = model, dt
        self.filter_ = _ModelEKF(model, dt, r)
        self.filter_.x = np.asarray(a0, float).reshape(r, 1).copy()
        self.filter_.P = np.asarray(P0, float) * self.initial_std_frac**2
        self.filter_.Q = process_noise(model.basis_, self.process_std_frac, dt)
        self.rep_std_ = (representation_std(model.basis_) if self.representation_std_mps is None
                         else float(self.representation_std_mps))
        self.first_ = True

    def step(self, obs: Observation) -> np.ndarray:
        f = self.filter_
        if not self.first_:
            f.predict()
        self.first_ = False
        C = obs.C
        R = measurement_noise(C.shape[0], obs.noise_std, self.rep_std_)
        f.update(obs.y.reshape(-1, 1), lambda x: C, lambda x: C @ x, R=R)
        return f.x[:, 0].copy()

    @property
    def covariance(self) -> np.ndarray:
        return self.filter_.P
