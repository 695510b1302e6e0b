"""Receding-horizon altitude planners (role ``Planner`` of ``romexp.interfaces``).

- ``SQPPlanner``: converged condensed SQP of the paper's MPC problem, warm start + multistart.
- ``RTIPlanner``: real-time iteration (one Gauss-Newton QP per step) on the same problem.
- ``OraclePlanner``: the SQP MPC planning in the true wind of the test span (ceiling).
- ``DPPlanner``: dynamic programming over (x, y, z) nodes on the predicted wind (global).
- ``HoldPlanner``: u = 0 (floor). ``GreedyPlanner``: one-step greedy StationSeeker-like rule.
- ``WindInterpolant``: the smooth CasADi interpolant of the basis' horizontal wind they share.
"""

from romexp.planners.baselines import GreedyPlanner, HoldPlanner
from romexp.planners.dp import DPPlanner
from romexp.planners.mpc import RTIPlanner, SQPPlanner
from romexp.planners.oracle import OraclePlanner
from romexp.planners.wind import WindInterpolant

__all__ = ["SQPPlanner", "RTIPlanner", "OraclePlanner", "HoldPlanner", "GreedyPlanner", "DPPlanner",
           "WindInterpolant"]
