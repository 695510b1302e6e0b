"""Unscented Kalman filter on the modal coefficients (filterpy), same model and noise as the EKF.

Sigma points (Van der Merwe, scaled: alpha, beta, kappa) are pushed through the discrete map
f_d (predict) and through y = C_k a (update); P0, Q and R as in ``romexp.estimators.noise``.
For a linear model and linear measurements it equals the Kalman filter, like the EKF.
Measurement size: as in the EKF, the filter's ``_dim_z`` and ``R`` are set to the current
observation's before each update (filterpy sizes its buffers from ``dim_z`` at construction),
and the measurement function is the current C_k.
"""

from __future__ import annotations

import numpy as np
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter

from romexp.estimators.noise import check_covariance_option, filter_covariances, measurement_noise, representation_std
from romexp.interfaces import FlowModel, Observation


class UKFEstimator:
    """UKF on the coefficients; ``covariance``, ``process_std_frac``, ``process_scale``,
    ``representation_std_mps``, ``initial_std_frac`` as in ``EKFEstimator``; alpha, beta, kappa
    the sigma-point parameters."""

    uses_truth = False

    def __init__(
        self,
        process_std_frac: float = 0.3,
        representation_std_mps: float | None = None,
        initial_std_frac: float = 1.0,
        alpha: float = 0.5,
        beta: float = 2.0,
        kappa: float = 0.0,
        covariance: str = "auto",
        process_scale: float = 1.0,
    ):
        self.process_std_frac = process_std_frac
        self.representation_std_mps = representation_std_mps
        self.initial_std_frac = initial_std_frac
        self.alpha, self.beta, self.kappa = alpha, beta, kappa
        self.covariance = check_covariance_option(covariance)
        self.process_scale = process_scale
        for name in ("process_std_frac", "initial_std_frac", "alpha", "process_scale"):
            if not getattr(self, name) > 0:
                raise ValueError(f"estimator.{name}={getattr(self, name)!r}: must be > 0")
        if representation_std_mps is not None and representation_std_mps < 0:
            raise ValueError(
                f"estimator.representation_std_mps={representation_std_mps!r}: must be >= 0 or null (auto)"
            )

    def reset(self, model: FlowModel, a0: np.ndarray, P0: np.ndarray, dt: float) -> None:
        r = np.size(a0)
        P, Q, self.covariance_source_ = filter_covariances(
            model, P0, dt, self.covariance, self.initial_std_frac, self.process_std_frac, self.process_scale
        )
        points = MerweScaledSigmaPoints(r, alpha=self.alpha, beta=self.beta, kappa=self.kappa)
        self.C_ = np.zeros((0, r))
        f = UnscentedKalmanFilter(
            dim_x=r, dim_z=1, dt=dt, fx=lambda a, dt: model.step(a, dt), hx=lambda a: self.C_ @ a, points=points
        )
        f.x = np.asarray(a0, float).copy()
        f.P = P
        f.Q = Q
        self.filter_ = f
        self.rep_std_ = (
            representation_std(model.basis_)
            if self.representation_std_mps is None
            else float(self.representation_std_mps)
        )
        self.first_ = True

    def step(self, obs: Observation) -> np.ndarray:
        f = self.filter_
        if self.first_:
            f.sigmas_f = f.points_fn.sigma_points(f.x, f.P)  # update at t0 needs sigma points of the prior
        else:
            f.predict()
        self.first_ = False
        if obs.C.shape[0] == 0:  # nothing measured: the prediction stands
            return np.asarray(f.x, float).copy()
        self.C_ = obs.C
        R = measurement_noise(obs.C.shape[0], obs.noise_std, self.rep_std_)
        f._dim_z, f.R = R.shape[0], R
        f.update(obs.y, R=R)
        return np.asarray(f.x, float).copy()

    @property
    def covariance_(self) -> np.ndarray:
        """The current error covariance P (r, r), m2 s-2."""
        return self.filter_.P
