"""Open-loop estimator: the ROM propagated from the initial estimate, no measurement used.

a_{k} = f_d(a_{k-1}),  a_0 given (the baseline the EKF must beat).
"""

from __future__ import annotations

import numpy as np

from romexp.interfaces import FlowModel, Observation


class OpenLoopEstimator:
    uses_truth = False

    def reset(self, model: FlowModel, a0: np.ndarray, P0: np.ndarray, dt: float) -> None:
        self.model_, self.dt_ = model, dt
        self.a_ = np.asarray(a0, float).copy()
        self.first_ = True

    def step(self, obs: Observation) -> np.ndarray:
        if not self.first_:
            self.a_ = self.model_.step(self.a_, self.dt_)
        self.first_ = False
        return self.a_.copy()
