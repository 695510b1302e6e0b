"""Converged SQP planner: the condensed SQP (``romexp.planners.base``) from the shifted previous
plan, with periodic multistart.

At the first plan, after a failure and every ``multistart_every``-th plan the SQP also runs
from the cold profiles (``n_starts`` of hold, climb, descend and ``n_level_starts`` level profiles),
each to convergence, and keeps the cheapest (``stats['multistart_changed']`` of
``stats['multistart_runs']`` counts how often a cold start won). With ``n_screen`` > 0 the
periodic re-checks solve only the n_screen cold starts of lowest rollout cost. In between, the
warm start alone gets at most ``warm_max_iter`` iterations (None: ``max_iter``): the next plans
continue from it, so iterations are spread over the sampling instants as in RTI.
"""

from dataclasses import dataclass

from romexp.planners.base import MPCBase
from romexp.planners.checks import check_int


@dataclass(eq=False, kw_only=True)
class SQPPlanner(MPCBase):
    """Condensed SQP solved to convergence, warm-started, with multistart.

    Own parameters: ``multistart_every`` (>= 1; 1 = cold starts at every plan), ``n_screen``
    (>= 0; 0 = solve every cold start), ``warm_max_iter`` (>= 1 or None). Defaults
    (= romexp/conf/planner/sqp.yaml) were chosen by the closed-loop cost J_cl against a
    reference solving every plan to convergence from 9 starts (benchmarks/NOTES.md).
    """

    multistart_every: int = 6
    n_screen: int = 2
    warm_max_iter: int | None = 4

    def __post_init__(self) -> None:
        super().__post_init__()
        self.multistart_every = check_int("multistart_every", self.multistart_every, 1)
        self.n_screen = check_int("n_screen", self.n_screen, 0)
        if self.warm_max_iter is not None:
            self.warm_max_iter = check_int("warm_max_iter", self.warm_max_iter, 1)

    def _solve(self, x0n, A):
        warm = self._shifted(float(x0n[2]))
        k = self.stats["plans"]
        if warm is None or self._fresh or self.multistart_every == 1 or k % self.multistart_every == 0:
            return self._multistart(x0n, A, warm, self.max_iter, self.hessian, self.n_screen)
        it = self.max_iter if self.warm_max_iter is None else self.warm_max_iter
        sol = self._iterate(warm, x0n, A, it, self.hessian)
        return sol, {"iterations_per_start": {"warm": sol.iterations}, "winner": "warm"}
