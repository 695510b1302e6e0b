"""The planner owns its horizon in steps (``romexp.planners.horizon``): horizon_h checked when it
is built, N = horizon_h / dt computed by the planner, and every caller asks the planner."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from romexp.errors import ScenarioError
from romexp.planners import DPPlanner, ForwardDPPlanner, GreedyPlanner, HoldPlanner, RTIPlanner, SQPPlanner
from romexp.planners.horizon import Horizon, planner_steps
from romexp.sim import Scenario

PLANNERS = [HoldPlanner, GreedyPlanner, SQPPlanner, RTIPlanner, DPPlanner, ForwardDPPlanner]


@pytest.mark.parametrize("cls", PLANNERS, ids=lambda c: c.__name__)
def test_every_planner_computes_its_own_steps(cls):
    p = cls(horizon_h=1.5)
    assert isinstance(p, Horizon)
    assert p.horizon_steps(600.0) == 9 and p.horizon_steps(1800.0) == 3
    assert planner_steps(p, Scenario(dt_min=10).dt) == 9
    msg = r"^planner\.horizon_h=1\.5 must be a positive whole multiple of scenario\.dt_min=20 min"
    with pytest.raises(ScenarioError, match=msg):
        p.horizon_steps(1200.0)
    with pytest.raises(ScenarioError, match=r"whole multiple of dt_s=700 min"):
        planner_steps(cls(horizon_h=1.0), 700.0 * 60, dt_key="dt_s")


@pytest.mark.parametrize("cls", PLANNERS, ids=lambda c: c.__name__)
@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), "six"])
def test_every_planner_checks_horizon_h_when_built(cls, bad):
    with pytest.raises(ValueError, match=r"^horizon_h must be a (finite number > 0|number), got"):
        cls(horizon_h=bad)


def test_a_protocol_only_planner_gets_the_same_rule_and_an_own_count_is_asked():
    assert planner_steps(SimpleNamespace(horizon_h=0.5), 600.0) == 3
    with pytest.raises(ScenarioError, match=r"planner\.horizon_h=0\.25"):
        planner_steps(SimpleNamespace(horizon_h=0.25), 600.0)

    class Own(SQPPlanner):
        def horizon_steps(self, dt, dt_key="scenario.dt_min"):
            return 4

    assert planner_steps(Own(horizon_h=1.0), 600.0) == 4  # the planner's answer, not a recomputation
