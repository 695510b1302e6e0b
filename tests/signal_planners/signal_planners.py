"""Planners for tests/test_signals.py: one long solve, during which the test sends a signal.

From call ``at_call`` on, ``plan`` writes ``marker`` (the test waits for it) and then
- mode "spin": loops in plain Python (arithmetic and short sleeps) for up to ``spin_s`` and, like a compiled solver that
  catches the interrupt, swallows whatever is raised meanwhile and returns a FAILED plan;
- mode "convert": spins likewise and turns the KeyboardInterrupt into a RuntimeError (what a
  solver's Python wrapper may raise), which the closed loop's ``except Exception`` sees;
- mode "casadi": one real CasADi/IPOPT solve (a Rosenbrock chain with an unreachable
  tolerance, minutes long if not interrupted); CasADi polls the signals itself and ends the
  solve as failed ('NonIpopt_Exception_Thrown').
A wrong interrupt handling lets the run go on after that single long call and finish.
"""

import time
from pathlib import Path

import numpy as np

from romexp.interfaces import PlanResult


class LongSolvePlanner:
    def __init__(
        self,
        horizon_h: float = 0.5,
        mode: str = "spin",
        marker: str = "solving",
        at_call: int = 1,
        spin_s: float = 30.0,
    ):
        if mode not in ("spin", "convert", "casadi"):
            raise ValueError(f"planner.mode={mode!r}: spin, convert or casadi")
        self.horizon_h, self.mode, self.marker, self.at_call, self.spin_s = horizon_h, mode, marker, at_call, spin_s
        self.calls = 0

    def setup(self, context):
        self.n = context.n_steps
        if self.mode == "casadi":
            import casadi as ca

            m = 400
            x = ca.MX.sym("x", m)
            f = ca.sumsqr(100 * (x[1:] - x[:-1] ** 2)) + ca.sumsqr(1 - x[:-1])
            g = ca.sin(x[: m // 2]) * ca.cos(x[m // 2 :])
            self.solver = ca.nlpsol(
                "long",
                "ipopt",
                {"x": x, "f": f, "g": g},
                {
                    "ipopt.max_iter": 10**7,
                    "ipopt.tol": 1e-30,
                    "ipopt.acceptable_iter": 10**7,
                    "ipopt.hessian_approximation": "limited-memory",
                    "ipopt.print_level": 0,
                    "ipopt.tiny_step_tol": 0.0,
                    "ipopt.tiny_step_y_tol": 0.0,
                    "ipopt.max_cpu_time": 120.0,
                    "print_time": False,
                },
            )
            self.m = m

    def _result(self, ok: bool, msg: str = "") -> PlanResult:
        return PlanResult(u=np.zeros(self.n), x=np.zeros((self.n + 1, 3)), success=ok, message=msg)

    def plan(self, x0, t, coeffs):
        k = self.calls
        self.calls += 1
        if k != self.at_call:
            return self._result(True)
        Path(self.marker).write_text(str(t))
        if self.mode == "casadi":
            self.solver(x0=-1.2 * np.ones(self.m), lbg=-0.1, ubg=0.1)
            return self._result(bool(self.solver.stats()["success"]), self.solver.stats()["return_status"])
        t0 = time.perf_counter()
        try:
            acc = 0
            while time.perf_counter() - t0 < self.spin_s:  # mostly asleep: the machine is shared
                acc += sum(range(100))
                time.sleep(0.002)
        except KeyboardInterrupt as exc:
            if self.mode == "convert":
                raise RuntimeError("solver stopped: user interruption") from None
            return self._result(False, f"swallowed {type(exc).__name__}")
        return self._result(False, "spun out")
