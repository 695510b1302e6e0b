"""Receding-horizon altitude planners (role ``Planner`` of ``romexp.interfaces``), one per algorithm
(config group ``planner``: hold, greedy, sqp, rti, dp, dp_forward); each takes ``wind`` "forecast" |
"truth" (``romexp.planners.truth``: plan in the true wind of the test span, the ceiling).

- ``HoldPlanner``: u = 0 (floor). ``GreedyPlanner``: one-step greedy StationSeeker-like rule.
- ``SQPPlanner``: converged condensed SQP of the paper's MPC problem, warm start + multistart
  (``initial``: a start planner, e.g. a DP, solved from at every multistart).
- ``RTIPlanner``: real-time iteration (one Gauss-Newton QP per step) on the same problem.
- ``DPPlanner``: backward dynamic programming over (x, y, z) nodes on the predicted wind (global).
- ``ForwardDPPlanner``: forward dynamic programming over the reachable states, merged by cell.
- ``CostSettings``: the station-keeping cost's settings (config group ``planner/cost``).
- ``WindInterpolant``: the smooth CasADi interpolant of the basis' horizontal wind they share.
Layout: ``checks`` (parameter checks), ``costs`` (the station cost and its settings), ``truth``
(the true wind on its own exact basis), ``condensed`` (the scaled, condensed problem and its
derivatives), ``qp`` (QP solver components: ``qp.ipm.CumsumIPM``, ``qp.conic.ConicQP``), ``base``
(shared parameters, SQP iteration, multistart, fallback), ``sqp``, ``rti``, ``dp`` (the backward DP
and the set-up both DPs share), ``dp_forward``, ``baselines``, ``wind``.
"""

from romexp.planners.baselines import GreedyPlanner, HoldPlanner
from romexp.planners.costs import CostSettings
from romexp.planners.dp import DPPlanner
from romexp.planners.dp_forward import ForwardDPPlanner
from romexp.planners.rti import RTIPlanner
from romexp.planners.sqp import SQPPlanner
from romexp.planners.wind import WindInterpolant

__all__ = [
    "CostSettings",
    "DPPlanner",
    "ForwardDPPlanner",
    "GreedyPlanner",
    "HoldPlanner",
    "RTIPlanner",
    "SQPPlanner",
    "WindInterpolant",
]
