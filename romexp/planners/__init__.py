"""Receding-horizon altitude planners (role ``Planner`` of ``romexp.interfaces``).

- ``SQPPlanner``: converged condensed SQP of the paper's MPC problem, warm start + multistart.
- ``RTIPlanner``: real-time iteration (one Gauss-Newton QP per step) on the same problem.
- ``OraclePlanner``: the SQP MPC planning in the true wind of the test span (ceiling).
- ``DPPlanner``: dynamic programming over (x, y, z) nodes on the predicted wind (global).
- ``HoldPlanner``: u = 0 (floor). ``GreedyPlanner``: one-step greedy StationSeeker-like rule.
- ``WindInterpolant``: the smooth CasADi interpolant of the basis' horizontal wind they share.
Layout: ``condensed`` (the scaled, condensed problem and its derivatives), ``qp`` (QP solver
components: ``qp.ipm.CumsumIPM``, ``qp.conic.ConicQP``), ``base`` (shared parameters, SQP
iteration, multistart, fallback), ``sqp``, ``rti``, ``oracle``, ``baselines``, ``wind``.
"""

from romexp.planners.baselines import GreedyPlanner, HoldPlanner
from romexp.planners.dp import DPPlanner
from romexp.planners.oracle import OraclePlanner
from romexp.planners.rti import RTIPlanner
from romexp.planners.sqp import SQPPlanner
from romexp.planners.wind import WindInterpolant

__all__ = ["DPPlanner", "GreedyPlanner", "HoldPlanner", "OraclePlanner", "RTIPlanner", "SQPPlanner", "WindInterpolant"]
