"""Oracle estimator: the true field's projection on the modes at each step (the ceiling).

    a_k = <v_true(t_k) - ubar, phi_i>
It reads ``Observation.truth_coeffs``, which the closed loop fills only for estimators
with ``uses_truth = True``.
"""

from __future__ import annotations

import numpy as np

from romexp.interfaces import FlowModel, Observation


class OracleEstimator:
    uses_truth = True

    def reset(self, model: FlowModel, a0: np.ndarray, P0: np.ndarray, dt: float) -> None:
        self.model_ = model

    def step(self, obs: Observation) -> np.ndarray:
        if obs.truth_coeffs is None:
            raise ValueError("estimator=oracle needs the true coefficients; the closed loop did not provide them")
        return np.asarray(obs.truth_coeffs, float).copy()
