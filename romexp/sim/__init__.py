"""The closed loop: scenario, true wind, sensors, and the receding-horizon simulation."""

from romexp.sim.loop import ClosedLoopResult, run_closed_loop
from romexp.sim.scenario import Scenario

__all__ = ["ClosedLoopResult", "Scenario", "run_closed_loop"]
