"""The source of a user's planner component (written into a tmp directory by the tests)."""

from __future__ import annotations

PLANNER = '''
import numpy as np
from romexp.interfaces import PlanResult


class ClimbPlanner:
    """Always climb at a fixed rate (a user's planner, outside romexp)."""

    def __init__(self, horizon_h: float = 0.5, rate_mps: float = 0.5):
        self.horizon_h, self.rate_mps = horizon_h, rate_mps

    def setup(self, context):
        self.n = context.n_steps

    def plan(self, x0, t, coeffs):
        u = np.full(self.n, self.rate_mps)
        return PlanResult(u=u, x=np.repeat(np.asarray(x0, float)[None], self.n + 1, axis=0))
'''
