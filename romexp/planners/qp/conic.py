"""CasADi ``conic`` plugins as condensed-QP solvers (``romexp.planners.qp``).

The QP is handed to CasADi with a dense Hessian and the constraint matrix A = c tril(ones)
(formed here, n x n). Plugins: "qpoases" (active set, hot-started from the same instance's
previous working set), "daqp" (dual active set), "osqp" (ADMM, tolerances 1e-9), "proxqp".
On the QPs of a 12 h closed loop their optimal values agree with ``CumsumIPM``'s to 1e-6
(relative); their cost per QP: benchmarks/results/timings.md.
"""

from __future__ import annotations

import numpy as np

from romexp.planners.qp import QPResult
from romexp.threads import quiet_stdout

PLUGINS = ("qpoases", "daqp", "osqp", "proxqp")


class ConicQP:
    """A CasADi conic plugin (``plugin``, one of ``PLUGINS``) for the condensed QP."""

    def __init__(self, plugin: str = "daqp") -> None:
        if plugin not in PLUGINS:
            raise ValueError(
                f"qp.plugin={plugin!r}: not a supported CasADi conic plugin; use one of {', '.join(PLUGINS)}"
            )
        self.plugin = str(plugin)

    def __repr__(self) -> str:
        return f"ConicQP(plugin={self.plugin!r})"

    def setup(self, n: int, c: float) -> None:
        import casadi as ca

        if int(n) < 1 or not float(c) > 0:
            raise ValueError(f"ConicQP.setup needs n >= 1 and c > 0, got n={n!r}, c={c!r}")
        self.n_, self.c_ = int(n), float(c)
        self.A_ = self.c_ * np.tril(np.ones((self.n_, self.n_)))
        opts: dict = {"error_on_fail": False}
        if self.plugin == "qpoases":
            opts["printLevel"] = "none"
        elif self.plugin == "osqp":
            opts["osqp"] = {"verbose": False, "eps_abs": 1e-9, "eps_rel": 1e-9}
        with quiet_stdout():  # qpOASES prints a licence banner when a solver is created
            self.fn_ = ca.conic(
                f"qp_{self.plugin}",
                self.plugin,
                {"h": ca.Sparsity.dense(self.n_, self.n_), "a": ca.DM(self.A_).sparsity()},
                opts,
            )
        self.backend_ = f"casadi {ca.__version__} conic {self.plugin}"  # type: ignore[attr-defined]  # not in casadi stubs

    def solve(self, H, g, lbx, ubx, lba, uba) -> QPResult:
        sol = self.fn_(h=H, g=g, a=self.A_, lba=lba, uba=uba, lbx=lbx, ubx=ubx)
        st = self.fn_.stats()
        x = np.asarray(sol["x"], float).ravel()
        ok = bool(st.get("success", False)) and bool(np.all(np.isfinite(x)))
        return QPResult(
            x=x,
            ok=ok,
            iterations=int(st.get("iter_count", 0) or 0),
            status="converged" if ok else str(st.get("return_status", "failed")),
        )
