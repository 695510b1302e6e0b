"""Structure-exploiting interior-point solver of the condensed QP (``romexp.planners.qp``).

The constraint matrix of the QP is a cumulative sum, so the Newton system reduces to one
n x n matrix assembly, one Cholesky and two triangular solves per iteration (the algorithm and
its stopping rule: ``romexp.planners.qp.ipm_kernel``): ~12 iterations from a cold start
whatever the active set (its cost per QP: benchmarks/results/timings.md). (qpOASES' active-set
hot start took ~80 working-set changes per QP in the closed loop: the horizon shifts by one step
per plan, so the previous working set is a poor guess.)
"""

from __future__ import annotations

import numpy as np

from romexp.planners.qp import QPResult
from romexp.planners.qp.ipm_kernel import BACKEND, cumsum_ipm


class CumsumIPM:
    """Mehrotra predictor-corrector IPM, compiled by numba (``backend_``, e.g. "numba 0.60.0").

    Parameters: ``tol`` (> 0) the relative primal / dual residual and complementarity target,
    ``max_iter`` (>= 1) the iteration limit.
    """

    def __init__(self, tol: float = 1e-8, max_iter: int = 50) -> None:
        if not (np.isfinite(tol) and tol > 0):
            raise ValueError(f"qp.tol must be > 0, got {tol!r}")
        if isinstance(max_iter, bool) or int(max_iter) != max_iter or max_iter < 1:
            raise ValueError(f"qp.max_iter must be an integer >= 1, got {max_iter!r}")
        self.tol = float(tol)
        self.max_iter = int(max_iter)

    def __repr__(self) -> str:
        return f"CumsumIPM(tol={self.tol:g}, max_iter={self.max_iter})"

    def setup(self, n: int, c: float) -> None:
        if int(n) < 1 or not float(c) > 0:
            raise ValueError(f"CumsumIPM.setup needs n >= 1 and c > 0, got n={n!r}, c={c!r}")
        self.n_, self.c_ = int(n), float(c)
        self.backend_ = BACKEND

    def solve(self, H, g, lbx, ubx, lba, uba) -> QPResult:
        n = self.n_
        args = [np.ascontiguousarray(H, dtype=float).reshape(n, n)]
        args += [np.ascontiguousarray(np.ravel(v), dtype=float) for v in (g, lbx, ubx, lba, uba)]
        x = np.empty(n)
        ret = int(cumsum_ipm(*args, self.c_, self.tol, self.max_iter, x))
        ok = ret > 0
        return QPResult(
            x=x,
            ok=ok,
            iterations=abs(ret),
            status="converged" if ok else ("non-finite data" if ret == 0 else "not converged"),
        )
