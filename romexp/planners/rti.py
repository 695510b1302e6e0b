"""Real-time iteration planner (Diehl et al. 2005) on the condensed problem (``romexp.planners.base``).

First call (and after ``reset`` or a failed plan): a converged multistart SQP (``max_iter``
iterations per start, Hessian ``first_hessian``). Later calls: ``rti_iter`` Gauss-Newton QP
steps around the shifted previous solution, rolled out from the current x0 (in the condensed
form the linearisation must include the new x0, so there is no separate preparation phase),
with Armijo halving. Cheap globalisation: the rollout costs of the cold profiles (and of the
start planner's plan, ``initial``, planned anew at every call) are compared with the RTI
iterate and, if one is cheaper, the same steps are taken from it (``stats['profile_switch']``).
The box of the QP comes from the altitudes of the shifted previous solution (its iterate),
then every step is projected on the actuator's bounds (``romexp.planners.base``).
"""

import math
from dataclasses import dataclass

from romexp.interfaces import PlanningContext
from romexp.planners.base import MPCBase
from romexp.planners.checks import check_int
from romexp.planners.wind import WindInterpolant


@dataclass(eq=False, kw_only=True)
class RTIPlanner(MPCBase):
    """Real-time iteration. Own parameters: ``rti_iter`` (>= 1) QP steps per call,
    ``first_hessian`` of the converged first call; ``n_level_starts`` defaults to 0 (the level
    profiles are compared at every call, so fewer of them). Defaults = romexp/conf/planner/rti.yaml.
    """

    n_level_starts: int = 0
    rti_iter: int = 1
    first_hessian: str = "exact"

    def __post_init__(self) -> None:
        super().__post_init__()
        self.rti_iter = check_int("rti_iter", self.rti_iter, 1)
        self.first_hessian = self._check_hessian("first_hessian", self.first_hessian)

    def setup(self, context: PlanningContext, wind: WindInterpolant | None = None) -> None:
        super().setup(context, wind)
        self.stats["profile_switch"] = 0

    def _solve(self, x0n, A):
        z0 = float(x0n[2])
        warm = self._shifted(z0)
        if warm is None or self._fresh:  # first call, after reset or a failure: converge
            return self._multistart(x0n, A, warm, self.max_iter, self.first_hessian)
        sol = self._iterate(warm, x0n, A, self.rti_iter, self.hessian)
        winner = "warm"
        cands = {**self._initial_start(x0n, A), **{name: self._profile(name, z0) for name in self._cold_names()}}
        for name, u0 in cands.items():
            _, f0 = self.problem_.rollout(x0n, u0, A)
            if math.isfinite(f0) and (not sol.ok or f0 < sol.cost):
                cand = self._iterate(u0, x0n, A, self.rti_iter, self.hessian, name)
                if cand.ok and (not sol.ok or cand.cost < sol.cost):
                    sol, winner = cand, name
        if winner != "warm":
            self.stats["profile_switch"] += 1
        return sol, {"winner": winner}
