"""A planner's horizon: ``horizon_h`` (h) checked once when the planner is built, and the number of
sampling steps N it spans, computed by the planner (``Horizon.horizon_steps``) and nowhere else.

The closed loop (``romexp.sim.loop``), the config check (``romexp.experiment.build``) and the agent
(``romexp.agent.Navigator``) ask the planner through ``planner_steps``; a user's planner that only
has the ``horizon_h`` of the ``Planner`` protocol gets the same rule.
"""

from __future__ import annotations

from romexp.conventions import HOUR
from romexp.errors import ScenarioError
from romexp.planners.checks import check_float


def check_horizon_h(value) -> float:
    """``horizon_h`` (h) as a finite float > 0 (``romexp.planners.checks``' message)."""
    return check_float("horizon_h", value, 0.0, strict=True)


def horizon_steps(horizon_h: float, dt: float, dt_key: str = "scenario.dt_min") -> int:
    """N = horizon_h / dt for a horizon (h) at the sampling step ``dt`` (s): a positive whole
    multiple of dt, else a ``ScenarioError`` naming ``planner.horizon_h`` and ``dt_key``."""
    n = float(horizon_h) * HOUR / float(dt)
    if not (float(horizon_h) > 0 and abs(n - round(n)) < 1e-6):
        raise ScenarioError(
            f"planner.horizon_h={horizon_h!r} must be a positive whole multiple of "
            f"{dt_key}={float(dt) / 60.0:g} min ({float(dt) / HOUR:g} h)"
        )
    return int(round(n))


class Horizon:
    """What every romexp planner has: ``horizon_h`` (h) and the step count it gives."""

    horizon_h: float

    def horizon_steps(self, dt: float, dt_key: str = "scenario.dt_min") -> int:
        """N: this planner's horizon in sampling steps of ``dt`` (s) (``horizon_steps``)."""
        return horizon_steps(self.horizon_h, dt, dt_key)


def planner_steps(planner, dt: float, dt_key: str = "scenario.dt_min") -> int:
    """N of ``planner`` at the sampling step ``dt`` (s): its own ``horizon_steps`` when it has one,
    else the same rule on its ``horizon_h``. ``dt_key`` names dt in the error (``dt_s`` for the agent)."""
    own = getattr(planner, "horizon_steps", None)
    return int(own(dt, dt_key)) if callable(own) else horizon_steps(planner.horizon_h, dt, dt_key)
