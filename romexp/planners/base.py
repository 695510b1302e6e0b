"""Shared shell of the MPC planners: parameters, set-up, the condensed SQP iteration, multistart,
and the never-raising ``plan`` with its fallback.

Problem (``romexp.planners.condensed``; seed paper eq. MPCopt), at sampling instant t with the
forecast coefficients a_i = coeffs[i] (rows 0..N-1 are used):
    min (1/N) sum_{i<N} [w_p ||x~_h,i - x~_ref||^2 + w_u u~_i^2] + w_terminal ||x~_h,N - x~_ref||^2
    s.t. x~_{i+1} = x~_i + dt [v_pred(x_i, a_i) / L; c u~_i],  0 <= z~_i <= 1,  |u~_i| <= 1
(positions in L = ``length_scale_km``, altitude in the band, input in u_max). The 1/N makes
w_p, w_u horizon-independent; defaults w_p = 1, w_u = 0.05, w_terminal = 2: a full climb rate
during the whole horizon costs as much as sitting 22 km (sqrt(0.05) L) from the target.

SQP (``_iterate``): QP in the step du of the condensed inputs (box |u~ + du| <= 1, altitude
bounds as cumulative-sum rows; the ``qp`` component, ``romexp.planners.qp``), Armijo
backtracking on J (every iterate is feasible: the constraints are linear); converged when the
step is < ``tol`` (inf-norm in u / u_max) or the relative cost decrease < ``tol_cost``. A failed
QP is retried once with CasADi daqp. The problem picks a wind layer, so it is nonconvex:
``_multistart`` solves from the warm start and the cold profiles (hold, climb, descend, levels)
and keeps the cheapest. Why not casadi ``nlpsol`` and the timing history: benchmarks/NOTES.md.

Actuation: ``context.actuator`` (``romexp.sim.actuator``) bounds the inputs by altitude; the QP
box is frozen at each iterate's altitudes and every iterate is projected by a forward sweep
(``CondensedProblem.feasible``), so at convergence the bounds hold at the plan's own altitudes;
u~ = u / u_max with u_max = ``context.u_max``. The symmetric actuator (or None) takes the closed
forms, unchanged. ``cost`` "quadratic" (above) or "twr" (the smoothed time outside the station
radius, ``smooth_km``, ``w_shape``; ``cost`` is a ``romexp.planners.costs.CostSettings``).
``wind`` "forecast" (the coefficients passed to ``plan``) or "truth" (the true wind of the test
span, ``romexp.planners.truth``: the planning ceiling). ``initial``: a planner (e.g.
``romexp.planners.dp.DPPlanner``) set up on the same context whose plan is one more start
("initial") wherever the cold starts are solved; it is never screened out.

``plan`` never raises: on any failure it returns ``success=False`` with the shifted previous
plan (or u = 0), rolled out with non-finite coefficients replaced by 0. BLAS is limited to one
thread inside ``plan`` (``romexp.threads``).

Parameters are dataclass fields: a subclass changes a default by redeclaring only that field
(``n_level_starts: int = 0``) and adds its own fields; the generated ``__init__`` carries the full
signature, which ``romexp.configcheck`` reads. This module and its subclasses' modules do not
use postponed annotations, so those hints are real objects wherever the subclass lives.
"""

import copy
import math
import time
import warnings
from dataclasses import dataclass
from typing import Any, Protocol, cast

import numpy as np

from romexp.conventions import HOUR, KM
from romexp.interfaces import PlanningContext, PlanResult
from romexp.planners.checks import check_choice, check_float, check_int
from romexp.planners.condensed import HESSIANS, PROFILES, CondensedProblem
from romexp.planners.costs import CostSettings, resolve_cost
from romexp.planners.horizon import Horizon, check_horizon_h
from romexp.planners.qp import QPSolver, resolve_qp
from romexp.planners.truth import TruthWind, check_wind
from romexp.planners.wind import WindInterpolant
from romexp.threads import single_thread_blas


def resolve_initial(value, key: str = "initial"):
    """The start planner: None, "dp" -> ``DPPlanner()``, a ``{_target_: ...}`` mapping (built),
    or an object with ``setup(context, wind)`` and ``plan(x0, t, coeffs)``; else a ValueError naming ``key``."""
    if value is None:
        return None
    if isinstance(value, str):
        if value != "dp":
            raise ValueError(
                f"{key}={value!r}: not a start planner; use null, dp or a component "
                "{_target_: romexp.planners.dp.DPPlanner, ...}"
            )
        from romexp.planners.dp import DPPlanner

        return DPPlanner()
    if isinstance(value, dict) or (hasattr(value, "_target_") and hasattr(value, "keys")):
        from hydra.utils import instantiate

        if "_target_" not in value:
            raise ValueError(f"{key}: a start planner mapping needs a _target_ (e.g. romexp.planners.dp.DPPlanner)")
        value = instantiate(value, _convert_="all")
    if not (callable(getattr(value, "setup", None)) and callable(getattr(value, "plan", None))):
        raise ValueError(
            f"{key}={value!r}: not a planner (needs setup(context, wind) and plan(x0, t, coeffs)); "
            "use null, dp or {_target_: romexp.planners.dp.DPPlanner, ...}"
        )
    return value


class StartPlanner(Protocol):
    """Role of the start planner (``initial``): set up on the MPC planner's context, sharing its
    wind interpolant when given one, then asked for a plan like any planner."""

    def setup(self, context: PlanningContext, wind: WindInterpolant | None = None) -> None: ...

    def plan(self, x0: np.ndarray, t: float, coeffs: np.ndarray) -> PlanResult: ...


@dataclass
class Solution:
    u: np.ndarray  # (N,) normalised inputs
    X: np.ndarray  # (3, N + 1) normalised states, X[:, 0] = x0
    cost: float
    iterations: int
    status: str
    ok: bool
    history: list | None = None  # cost after each accepted iteration


@dataclass(eq=False, kw_only=True)
class MPCBase(Horizon):
    """Shared parameters (defaults = romexp/conf/planner/sqp.yaml) and machinery; see the module.

    ``horizon_h`` (h, > 0; N comes from the context), ``cost`` the station-keeping cost's settings
    (``romexp.planners.costs.CostSettings``, or its kind "quadratic" | "twr"), ``wind`` "forecast" |
    "truth", ``n_starts`` cold altitude profiles (0..3 of hold, climb, descend), ``n_level_starts``
    level profiles (>= 0), ``max_iter`` SQP iterations per start (>= 1), ``tol`` (> 0, QP step
    in u / u_max), ``tol_cost`` (>= 0, relative cost decrease), ``hessian`` "exact" |
    "vertical" | "gauss-newton", ``qp`` the QP component (``romexp.planners.qp``, or a
    shorthand string), ``spline_degree`` (1..3) of the wind interpolant; ``initial``
    null, "dp" (``DPPlanner()``), a ``{_target_: ...}`` planner mapping or a planner instance
    (what Hydra passes after building the mapping) used as one more start.
    """

    horizon_h: float = 6.0
    cost: CostSettings | str = "quadratic"
    wind: str = "forecast"
    n_starts: int = 3
    n_level_starts: int = 5
    max_iter: int = 30
    tol: float = 1e-3
    tol_cost: float = 1e-4
    hessian: str = "gauss-newton"
    qp: QPSolver | str = "ipm"
    spline_degree: int = 3
    initial: str | dict | None = None

    def __post_init__(self) -> None:
        self.horizon_h = check_horizon_h(self.horizon_h)
        self.cost = resolve_cost(self.cost)
        self.wind = check_wind(self.wind)
        self.tol_cost = check_float("tol_cost", self.tol_cost, 0.0, strict=False)
        self.tol = check_float("tol", self.tol, 0.0, strict=True)
        self.n_starts = check_int("n_starts", self.n_starts, 0, len(PROFILES))
        self.n_level_starts = check_int("n_level_starts", self.n_level_starts, 0)
        self.max_iter = check_int("max_iter", self.max_iter, 1)
        self.spline_degree = check_int("spline_degree", self.spline_degree, 1, 3)
        self.hessian = self._check_hessian("hessian", self.hessian)
        self.qp = resolve_qp(self.qp, "qp")
        self.initial = resolve_initial(self.initial, "initial")

    # The fields' hints say what a config may give (``romexp.configcheck`` reads them);
    # ``__post_init__`` resolves ``qp`` to a QPSolver and ``initial`` to a start planner or None.
    @property
    def _costs(self) -> CostSettings:
        return cast(CostSettings, self.cost)

    @property
    def uses_truth(self) -> bool:
        """It (or its start planner) plans in the true wind: the closed loop then passes the test span."""
        return self.wind == "truth" or bool(getattr(self.initial, "uses_truth", False))

    @property
    def _qp_solver(self) -> QPSolver:
        return cast(QPSolver, self.qp)

    @property
    def _start_planner(self) -> StartPlanner | None:
        return cast("StartPlanner | None", self.initial)

    @staticmethod
    def _check_hessian(key: str, value) -> str:
        return check_choice(key, value, HESSIANS)

    # ------------------------------------------------------------------ set-up
    def setup(self, context: PlanningContext, wind: WindInterpolant | None = None) -> None:
        """Build the wind interpolant, the condensed problem and the QP solvers once (in the true
        wind of ``context.truth`` for ``wind="truth"``, ``romexp.planners.truth``)."""
        context, self.truth_ = TruthWind.for_planner(self.wind, context)
        if self.truth_ is not None:
            wind = None  # the truth's own basis
        self.context = context
        self.N = N = int(context.n_steps)
        self.dt = dt = float(context.dt)
        self.z_min, self.z_max, self.u_max = float(context.z_min), float(context.z_max), float(context.u_max)
        if N < 1 or not self.z_max > self.z_min or not self.u_max > 0:
            raise ValueError("need n_steps >= 1, z_max > z_min and u_max > 0")
        if abs(N * dt - self.horizon_h * HOUR) > 0.5 * dt:
            warnings.warn(
                f"context.n_steps * dt = {N * dt / HOUR:g} h differs from horizon_h = {self.horizon_h:g} h; "
                "using context.n_steps",
                stacklevel=2,
            )
        costs = self._costs
        self.L = costs.length_scale_km * KM
        self.Hz = self.z_max - self.z_min
        self.interpolant = wind if wind is not None else WindInterpolant.build(context.basis, degree=self.spline_degree)
        self.r = self.interpolant.n_modes
        self.problem_ = CondensedProblem(
            self.interpolant,
            N,
            dt,
            self.z_min,
            self.z_max,
            self.u_max,
            context.target,
            self.L,
            costs.w_p,
            costs.w_u,
            costs.w_terminal,
            cost=costs.kind,
            radius=float(context.radius),
            smooth=costs.smooth_km * KM,
            w_shape=costs.w_shape,
            actuator=context.actuator,
        )
        start = self._start_planner
        if start is not None:  # shares the interpolant when it is the same spline
            same = getattr(start, "spline_degree", None) == self.spline_degree
            start.setup(context, self.interpolant if same else None)
        self._call: tuple = (None, 0.0)  # (x0 m, t) of the current plan, for the start planner
        self.c = self.problem_.c
        # one QP solver per start: a hot-starting solver's previous working set is a good guess
        # only for the same start's next iteration (or next plan), not another start's
        self._qps: dict[str, QPSolver] = {}
        self._qp_backup: QPSolver | None = None if getattr(self.qp, "plugin", None) == "daqp" else resolve_qp("daqp")
        if self._qp_backup is not None:
            self._qp_backup.setup(N, self.c)
        self._prev: np.ndarray | None = None  # normalised u of the last plan
        self._fresh = True  # no successful plan since setup / reset / a failure
        self.stats: dict[str, Any] = {
            "plans": 0,
            "failures": 0,
            "multistart_runs": 0,
            "multistart_changed": 0,
            "winner": {},
            "iterations": [],
            "qp_failures": 0,
            "initial_failures": 0,
            "qp_backend": getattr(self._qp_for("warm"), "backend_", type(self.qp).__name__),
        }

    def _qp_for(self, slot: str) -> QPSolver:
        qp = self._qps.get(slot)
        if qp is None:
            qp = self._qps[slot] = copy.copy(self._qp_solver)
            qp.setup(self.N, self.c)
        return qp

    def _cold_names(self) -> list[str]:
        """The first ``n_starts`` of hold, climb, descend, then ``n_level_starts`` level profiles."""
        return list(PROFILES[: self.n_starts]) + [f"level{k}" for k in range(1, self.n_level_starts + 1)]

    def _profile(self, name: str, z0: float) -> np.ndarray:
        return self.problem_.profile(name, z0, self.n_level_starts)

    def _initial_start(self, x0n, A) -> dict[str, np.ndarray]:
        """{"initial": the start planner's plan in u / u_max, projected} (empty without one or
        when it fails)."""
        start = self._start_planner
        if start is None:
            return {}
        x0, t = self._call
        res = start.plan(x0, t, A.T)
        u = np.asarray(res.u, float)
        if not (res.success and u.shape == (self.N,) and np.all(np.isfinite(u))):
            self.stats["initial_failures"] += 1
            return {}
        return {"initial": self.problem_.feasible(u / self.u_max, float(x0n[2]))}

    def _shifted(self, z0: float) -> np.ndarray | None:
        if self._prev is None:
            return None
        return self.problem_.feasible(np.concatenate([self._prev[1:], self._prev[-1:]]), z0)

    # ------------------------------------------------------------- SQP
    def _qp_step(
        self, X, u, A, z0, hess, slot: str = "warm"
    ) -> tuple[np.ndarray | None, float, str, np.ndarray | None]:
        P = self.problem_
        grad, H = P.gradient_hessian(X, u, A, hess)
        if not (np.all(np.isfinite(grad)) and np.all(np.isfinite(H))):
            return None, 0.0, "non-finite derivatives", None
        lbx, ubx, lba, uba = P.qp_bounds(u, z0)
        status = "?"
        for qp in (self._qp_for(slot), self._qp_backup):
            if qp is None:
                continue
            res = qp.solve(H, grad, lbx, ubx, lba, uba)
            if res.ok and np.all(np.isfinite(res.x)):
                return res.x, float(grad @ res.x), "ok", P.qp_pins(res.x, lbx, ubx)
            status = res.status
            self.stats["qp_failures"] += 1
        return None, 0.0, f"QP failed ({status})", None

    def _iterate(self, u0, x0n, A, max_iter, hess, slot: str = "warm") -> Solution:
        """Condensed SQP from u0 (made feasible); at most ``max_iter`` QP steps, Armijo
        backtracking (halving, >= 2^-10) on J."""
        P = self.problem_
        z0 = float(x0n[2])
        u = P.feasible(u0, z0)
        X, f = P.rollout(x0n, u, A)
        hist = [f]
        if not math.isfinite(f):
            return Solution(u, X, f, 0, "non-finite rollout", False, hist)
        it, status = 0, "max_iter"
        for it in range(1, max_iter + 1):
            du, slope, msg, pin = self._qp_step(X, u, A, z0, hess, slot)
            if du is None:
                return Solution(u, X, f, it, msg, False, hist)
            step = float(np.max(np.abs(du)))
            if step < 1e-12 or slope >= 0.0:
                status = "converged"
                break
            alpha, accepted = 1.0, False
            for _ in range(11):
                un = P.step_project(u + alpha * du, z0, pin)
                Xn, fn = P.rollout(x0n, un, A)
                if math.isfinite(fn) and fn <= f + 1e-4 * alpha * slope:
                    accepted = True
                    break
                alpha *= 0.5
            if not accepted:
                status = "converged (no descent along the QP step)"
                break
            df = f - fn
            u, X, f = un, Xn, fn
            hist.append(f)
            if step < self.tol or df <= self.tol_cost * max(1.0, abs(f)):
                status = "converged"
                break
        return Solution(u, X, f, it, status, True, hist)

    def _multistart(self, x0n, A, warm, max_iter, hess, n_screen: int = 0) -> tuple[Solution, dict]:
        """Solve from the warm start (if any) and the cold profiles; keep the cheapest. With a warm
        start and 0 < n_screen < #cold starts, only the n_screen cold starts of lowest rollout
        cost are solved. (Screening after a few iterations was tried and dropped: on the
        built-in Navier-Stokes wind a cold start needed 10-22 iterations to beat the warm one.)
        The start planner's plan (``initial``) is always solved."""
        z0 = float(x0n[2])
        sols: dict[str, Solution] = {}
        if warm is not None:
            sols["warm"] = self._iterate(warm, x0n, A, max_iter, hess)
        names = self._cold_names() or (["hold"] if warm is None else [])
        starts = {name: self._profile(name, z0) for name in names}
        screened = {}
        if warm is not None and 0 < n_screen < len(starts):
            screened = {name: self.problem_.rollout(x0n, u0, A)[1] for name, u0 in starts.items()}
            keep = sorted(screened, key=lambda k: screened[k] if math.isfinite(screened[k]) else math.inf)
            starts = {name: starts[name] for name in keep[:n_screen]}
        for name, u0 in {**self._initial_start(x0n, A), **starts}.items():
            sols[name] = self._iterate(u0, x0n, A, max_iter, hess, name)
        ok = {k: s for k, s in sols.items() if s.ok and math.isfinite(s.cost)}
        info = {
            "iterations_per_start": {k: s.iterations for k, s in sols.items()},
            "cost_per_start": {k: s.cost for k, s in sols.items()},
            "status_per_start": {k: s.status for k, s in sols.items()},
            "history_per_start": {k: s.history for k, s in sols.items()},
            "total_iterations": int(sum(s.iterations for s in sols.values())),
        }
        if screened:
            info["screened_cost"] = screened
        if not ok:
            return next(iter(sols.values())), info
        best = min(ok, key=lambda k: ok[k].cost)
        if "warm" in ok and ok["warm"].cost - ok[best].cost <= 1e-6 * max(1.0, abs(ok[best].cost)):
            best = "warm"  # ties go to the warm start (keeps the plan continuous)
        info["winner"] = best
        if "warm" in ok and len(ok) > 1:
            self.stats["multistart_runs"] += 1
            if best != "warm":
                self.stats["multistart_changed"] += 1
        self.stats["winner"][best] = self.stats["winner"].get(best, 0) + 1
        return ok[best], info

    # ------------------------------------------------------------- interface
    def _normalise(self, x0: np.ndarray) -> np.ndarray:
        x0 = np.asarray(x0, float).reshape(3)
        return np.array([x0[0] / self.L, x0[1] / self.L, (x0[2] - self.z_min) / self.Hz])

    def _coeff_matrix(self, coeffs: np.ndarray) -> np.ndarray:
        C = np.asarray(coeffs, float)
        if C.ndim != 2 or C.shape[1] != self.r:
            raise ValueError(f"coeffs must be (N + 1, {self.r}), got {C.shape}")
        if C.shape[0] < self.N:  # short forecast: hold the last row
            C = np.vstack([C, np.repeat(C[-1:], self.N - C.shape[0], axis=0)])
        return np.ascontiguousarray(C[: self.N].T)  # (r, N)

    def _result(self, sol: Solution, t_start: float, success: bool, message: str, info: dict) -> PlanResult:
        X = sol.X
        x = np.stack([X[0] * self.L, X[1] * self.L, self.z_min + self.Hz * X[2]], axis=1)
        return PlanResult(
            u=sol.u * self.u_max,
            x=x,
            success=success,
            solve_time_s=time.perf_counter() - t_start,
            iterations=int(sol.iterations),
            cost=float(sol.cost),
            message=message,
            info=info,
        )

    def _fallback(self, x0, coeffs, t_start, message) -> PlanResult:
        """Shifted previous plan (or hold), rolled out with non-finite coefficients set to 0."""
        self.stats["failures"] += 1
        self._fresh = True
        try:
            x0n = self._normalise(np.nan_to_num(np.asarray(x0, float)))
            try:
                A = np.nan_to_num(self._coeff_matrix(coeffs), nan=0.0, posinf=0.0, neginf=0.0)
            except Exception:
                A = np.zeros((self.r, self.N))
            u = self._shifted(float(x0n[2]))
            if u is None:
                u = np.zeros(self.N)
            X, f = self.problem_.rollout(x0n, u, A)
            self._prev = u
            return self._result(Solution(u, X, f, 0, message, False), t_start, False, message, {"fallback": True})
        except Exception as exc:  # last resort: hold, straight-line positions
            x = np.repeat(np.asarray(x0, float).reshape(1, 3), self.N + 1, axis=0)
            return PlanResult(
                u=np.zeros(self.N),
                x=x,
                success=False,
                solve_time_s=time.perf_counter() - t_start,
                message=f"{message}; fallback failed: {exc}",
                info={"fallback": True},
            )

    def plan(self, x0: np.ndarray, t: float, coeffs: np.ndarray) -> PlanResult:
        t_start = time.perf_counter()
        if self.truth_ is not None:  # wind="truth": the forecast passed in is ignored
            coeffs = self.truth_.at(t, self.dt, self.N)
        try:
            x0n = self._normalise(x0)
            A = self._coeff_matrix(coeffs)
            if not (np.all(np.isfinite(x0n)) and np.all(np.isfinite(A))):
                return self._fallback(x0, coeffs, t_start, "non-finite x0 or coeffs")
            self._call = (np.asarray(x0, float).reshape(3).copy(), float(t))
            with single_thread_blas():
                sol, info = self._solve(x0n, A)
        except Exception as exc:  # never raise into the closed loop
            return self._fallback(x0, coeffs, t_start, f"planner error: {type(exc).__name__}: {exc}")
        if not sol.ok:
            return self._fallback(x0, coeffs, t_start, f"solver failed: {sol.status}")
        self._prev = sol.u.copy()
        self._fresh = False
        self.stats["plans"] += 1
        self.stats["iterations"].append(int(sol.iterations))
        return self._result(sol, t_start, True, sol.status, info)

    def reset(self) -> None:
        """Forget the warm start (e.g. between episodes)."""
        self._prev = None
        self._fresh = True

    def _solve(self, x0n, A) -> tuple[Solution, dict]:
        raise NotImplementedError(f"{type(self).__name__} must define _solve (the per-call strategy)")
