"""A planner's horizon: ``horizon_h`` (h) checked once when the planner is built, and the number of
sampling steps N it spans, computed by the planner (``Horizon.horizon_steps``) and nowhere else.

The closed loop (``romexp.sim.loop``), the config check (``romexp.experiment.build``) and the agent
(``romexp.agent.Navigator``) ask the planner through ``planner_steps`` (``romexp.interfaces``,
beside the ``Planner`` protocol, so that the simulation layer needs no planner module); a user's
planner that only has the protocol's ``horizon_h`` gets the same rule.
"""

from __future__ import annotations

from romexp.interfaces import horizon_steps, planner_steps
from romexp.planners.checks import check_float

__all__ = ["Horizon", "check_horizon_h", "horizon_steps", "planner_steps"]


def check_horizon_h(value) -> float:
    """``horizon_h`` (h) as a finite float > 0 (``romexp.planners.checks``' message)."""
    return check_float("horizon_h", value, 0.0, strict=True)


class Horizon:
    """What every romexp planner has: ``horizon_h`` (h) and the step count it gives."""

    horizon_h: float

    def horizon_steps(self, dt: float, dt_key: str = "scenario.dt_min") -> int:
        """N: this planner's horizon in sampling steps of ``dt`` (s) (``horizon_steps``)."""
        return horizon_steps(self.horizon_h, dt, dt_key)
