"""Unscented Kalman filter on the modal coefficients (filterpy), same model and noise as the EKF.

Sigma points (Van der Merwe, scaled: alpha, beta, kappa) are pushed through the discrete map
f_d (predict) and through y = C_k a (update); Q and R as in ``romexp.estimators.noise``.
For a linear model and linear measurements it equals the Kalman filter, like the EKF.
"""

from __future__ import annotations

import numpy as np
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter

from romexp.estimators.noise import measurement_noise, process_noise, representation_std
from romexp.interfaces import FlowModel, Observation


class UKFEstimator:
    uses_truth = False

    def __init__(self, process_std_frac: float = 0.3, representation_std_mps: float | None = None,
                 initial_std_frac: float = 1.0, alpha: float = 0.5, beta: float = 2.0, kappa: float = 0.0):
        self.process_std_frac = process_std_frac
        self.representation_std_mps = representation_std_mps
        self.initial_std_frac = initial_std_frac
        self.alpha, self.beta, self.kappa = alpha, beta, kappa
        for name in ("process_std_frac", "initial_std_frac", "alpha"):
            if not getattr(self, name) > 0:
                raise ValueError(f"estimator.{name}={getattr(self, name)!r}: must be > 0")

    def reset(self, model: FlowModel, a0: np.ndarray, P0: np.ndarray, dt: float) -> None:
        r = np.size(a0)
        points = MerweScaledSigmaPoints(r, alpha=self.alpha, beta=self.beta, kappa=self.kappa)
        f = UnscentedKalmanFilter(dim_x=r, dim_z=1, dt=dt, fx=lambda a, dt: model.step(a, dt),
                                  hx=lambda a: a[:1], points=points)
        f.x = np.asarray(a0, float).copy()
        f.P = np.asarray(P0, float) * self.initial_std_frac**2
        f.Q = process_noise(model.basis_, self.process_std_frac, dt)
        self.filter_ = f
        self.rep_std_ = (representation_std(model.basis_) if self.representation_std_mps is None
                         else float(self.representation_std_mps))
        self.first_ = True

    def step(self, obs: Observation) -> np.ndarray:
        f = self.filter_
        if self.first_:
            f.sigmas_f = f.points_fn.sigma_points(f.x, f.P)  # update at t0 needs sigma points of the prior
        else:
            f.predict()
        self.first_ = False
        C = obs.C
        R = measurement_noise(C.shape[0], obs.noise_std, self.rep_std_)
        f.update(obs.y, R=R, hx=lambda a: C @ a)
        return np.asarray(f.x, float).copy()

    @property
    def covariance(self) -> np.ndarray:
        return self.filter_.P
