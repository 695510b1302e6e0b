"""Model-predictive altitude planners: converged SQP and real-time iteration (RTI).

Problem (seed paper eqs. agentdyn, discrete, MPCopt, stagecost), at sampling instant t with
forecast coefficients a_i = coeffs[i] (the ROM forecast at t + i dt; rows 0..N-1 are used):
    x_{i+1} = x_i + dt [v_pred(x_i, a_i) + u_i e_z],           i = 0 .. N-1   (explicit Euler)
    min  sum_{i<N} w_p ||x_h,i - x_ref||^2 + w_u u_i^2  +  w_terminal ||x_h,N - x_ref||^2
    s.t. z_min <= z_i <= z_max (i = 1..N),  |u_i| <= u_max
with v_pred the horizontal wind of the basis (``romexp.planners.wind``: cubic B-spline,
clamped to the grid box), x_h = (x, y). A start outside [z_min, z_max] relaxes the altitude
bounds just enough to stay feasible (the plan returns into the band at full rate).

Scaling (what the solver sees, and what ``PlanResult.cost`` reports)
    horizontal positions in units of L = ``length_scale_km`` (100 km):  x~ = x / L
    altitude normalised to the band:  z~ = (z - z_min) / (z_max - z_min)  in [0, 1]
    input normalised by the bound:    u~ = u / u_max                      in [-1, 1]
    J = (1/N) sum_{i<N} [w_p ||x~_h,i - x~_ref||^2 + w_u u~_i^2] + w_terminal ||x~_h,N - x~_ref||^2
The 1/N makes w_p, w_u horizon-independent (stage terms are time averages) and w_terminal
the weight of the end point relative to the stage average. Defaults w_p = 1, w_u = 0.05,
w_terminal = 2: climbing at full rate during the whole horizon costs as much as sitting
22 km (sqrt(0.05) L) from the target, so the planner moves whenever a layer change gains
more than a few km; the end point counts twice the average (the paper's final-distance
metric) without making the plan ignore the path. The i = 0 term is a constant, kept in J.

Method, shared by both planners (a condensed SQP, written here rather than casadi
``nlpsol``, see below). The altitude is LINEAR in the inputs,
z~_i = z~_0 + c sum_{j<i} u~_j with c = dt u_max / (z_max - z_min), so the problem is
condensed onto the N inputs. Built ONCE in ``setup`` (x0, target and coefficients are plain
inputs, i.e. parameters; nothing is rebuilt per step): the Euler rollout (CasADi
``mapaccum`` over SX with the spline as one call node), the mapped stage Jacobian of the
wind, the mapped curvature lambda . d2v/dx2, and a dense CasADi ``conic`` QP solver
(qpOASES; daqp as automatic fallback). Per iteration: rollout -> stage Jacobians ->
sensitivities dx_i/du by forward recursion and the adjoint by backward recursion (NumPy) ->
gradient and Hessian; ``hessian="exact"`` adds the wind curvature to the Gauss-Newton part
and clips eigenvalues to keep the QP convex (``"vertical"``: only d2v/dz2;
``"gauss-newton"``: none) -> QP in du (box |u~ + du| <= 1, the altitude bounds as N
triangular rows) -> Armijo backtracking on J (every iterate is feasible: the constraints are
linear). Converged when the QP step is < ``tol`` (inf-norm in u / u_max) or the relative cost
decrease < ``tol_cost``.

Why not casadi ``nlpsol``: on the multiple-shooting form of the same NLP (N = 72, r = 10,
random smooth modes, cold start) sqpmethod took 80-250 ms per solve with the exact Hessian
(eigen-clip) and hpipm or qrqp, 0.2-4 s with qrqp/qpOASES on the raw indefinite Hessian,
failed with daqp/osqp; Gauss-Newton via ``hess_lag`` hit its iteration limit; IPOPT took
60-120 ms. The condensed SQP solves those problems in tens of ms, the warm-started ones
of a closed loop in ~30 ms (N = 36) and ~100 ms (N = 72) of CPU.

Local minima: the problem chooses a wind layer, so it is nonconvex. ``SQPPlanner`` solves
from the shifted previous plan (warm start) and, at the first plan and every
``multistart_every``-th plan, also from ``n_starts`` altitude profiles (hold, climb to the
top, descend to the bottom, each at full rate) solved to convergence, keeping the lowest
cost; ``planner.stats`` counts how often a cold start won (``multistart_changed`` of
``multistart_runs``). ``RTIPlanner``: see its docstring.

``plan`` never raises: on any failure (non-finite forecast, QP failure, wrong shapes) it
returns ``success=False`` with the shifted previous plan (or u = 0), rolled out with the
non-finite coefficients replaced by 0 (the mean wind), so the closed loop can continue.
BLAS is limited to one thread inside ``plan`` (threadpoolctl): multi-threaded OpenBLAS on
these small matrices was 100x slower on shared cores.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import sys
import time
import warnings
from dataclasses import dataclass

import casadi as ca
import numpy as np

from romexp.conventions import HOUR, KM
from romexp.interfaces import PlanningContext, PlanResult
from romexp.planners.wind import WindInterpolant

_PROFILES = ("hold", "climb", "descend")
_HESSIANS = ("exact", "vertical", "gauss-newton")
_BLAS_CONTROLLER = None


def _single_thread_blas():
    """Context limiting BLAS to one thread (multi-threaded OpenBLAS on these 72x72 matrices is
    100x slower than serial when cores are shared: eigh took 150 ms instead of 0.5 ms)."""
    global _BLAS_CONTROLLER
    try:
        if _BLAS_CONTROLLER is None:
            from threadpoolctl import ThreadpoolController

            _BLAS_CONTROLLER = ThreadpoolController()
        return _BLAS_CONTROLLER.limit(limits=1, user_api="blas")
    except Exception:  # threadpoolctl missing: run as is
        import contextlib

        return contextlib.nullcontext()


@dataclass
class _Solution:
    u: np.ndarray  # (N,) normalised inputs
    X: np.ndarray  # (3, N + 1) normalised states, X[:, 0] = x0
    cost: float
    iterations: int
    status: str
    ok: bool
    history: list | None = None  # cost after each accepted iteration


def _c_fflush() -> None:
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except Exception:
        pass


@contextlib.contextmanager
def _quiet_stdout():
    """Silence stdout, C level and Python level (qpOASES prints a licence banner when a solver
    is created; CasADi may route it through Python's ``sys.stdout``)."""
    try:
        sys.stdout.flush()
        saved = os.dup(1)
        devnull = os.open(os.devnull, os.O_WRONLY)
    except Exception:
        with contextlib.redirect_stdout(io.StringIO()):
            yield
        return
    os.dup2(devnull, 1)
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            yield
    finally:
        _c_fflush()  # what the C library buffered must go to /dev/null, not to the restored fd
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


def _make_qp(solver: str, N: int, Az: np.ndarray) -> ca.Function:
    opts: dict = {"error_on_fail": False}
    if solver == "qpoases":
        opts["printLevel"] = "none"
    elif solver == "osqp":
        opts["osqp"] = {"verbose": False, "eps_abs": 1e-9, "eps_rel": 1e-9}
    elif solver == "qrqp":
        opts.update(print_iter=False, print_header=False)
    with _quiet_stdout():
        return ca.conic(f"qp_{solver}", solver, {"h": ca.Sparsity.dense(N, N), "a": ca.DM(Az).sparsity()}, opts)


class _MPCBase:
    """Shared set-up, condensed SQP iteration, multistart and fallback logic."""

    horizon_h: float

    def __init__(
        self,
        horizon_h: float = 6.0,
        w_p: float = 1.0,
        w_u: float = 0.05,
        w_terminal: float = 2.0,
        n_starts: int = 3,
        max_iter: int = 30,
        tol: float = 1e-3,
        hessian: str = "exact",
        qpsol: str = "qpoases",
        length_scale_km: float = 100.0,
        spline_degree: int = 3,
        multistart_every: int = 6,
        tol_cost: float = 1e-4,
    ) -> None:
        if not float(horizon_h) > 0:
            raise ValueError(f"horizon_h must be > 0, got {horizon_h!r}")
        self.horizon_h = float(horizon_h)
        self.w_p = float(w_p)
        self.w_u = float(w_u)
        self.w_terminal = float(w_terminal)
        self.n_starts = int(n_starts)
        self.max_iter = int(max_iter)
        self.tol = float(tol)
        self.hessian = str(hessian)
        self.qpsol = str(qpsol)
        self.length_scale_km = float(length_scale_km)
        self.spline_degree = int(spline_degree)
        self.multistart_every = int(multistart_every)
        self.tol_cost = float(tol_cost)
        if self.hessian not in _HESSIANS:
            raise ValueError(f"hessian must be one of {_HESSIANS}, got {hessian!r}")

    # ------------------------------------------------------------------ set-up
    def setup(self, context: PlanningContext, wind: WindInterpolant | None = None) -> None:
        """Build the wind interpolant, the CasADi Functions and the QP solver once."""
        self.context = context
        self.N = N = int(context.n_steps)
        self.dt = dt = float(context.dt)
        self.z_min, self.z_max, self.u_max = float(context.z_min), float(context.z_max), float(context.u_max)
        if N < 1 or not self.z_max > self.z_min or not self.u_max > 0:
            raise ValueError("need n_steps >= 1, z_max > z_min and u_max > 0")
        if abs(N * dt - self.horizon_h * HOUR) > 0.5 * dt:
            warnings.warn(f"context.n_steps * dt = {N * dt / HOUR:g} h differs from horizon_h = {self.horizon_h:g} h; "
                          "using context.n_steps", stacklevel=2)
        self.L = L = self.length_scale_km * KM
        self.Hz = Hz = self.z_max - self.z_min
        self.c = dt * self.u_max / Hz  # normalised climb per step at full rate
        self.wind = wind if wind is not None else WindInterpolant.build(context.basis, degree=self.spline_degree)
        self.r = r = self.wind.n_modes
        self.target_n = np.asarray(context.target, float)[:2] / L

        xs = ca.SX.sym("x", 3)
        us = ca.SX.sym("u")
        a = ca.SX.sym("a", r)
        pos = ca.vertcat(L * xs[0], L * xs[1], self.z_min + Hz * xs[2])
        dv = (dt / L) * self.wind.function(pos, a)  # normalised horizontal displacement per step
        step = ca.Function("step", [xs, us, a], [xs + ca.vertcat(dv, self.c * us)])
        self._roll = step.mapaccum("roll", N)  # (x0, U 1xN, A rxN) -> X 3xN (x_1..x_N)
        D = ca.jacobian(dv, xs)  # 2x3
        self._jac = ca.Function("wind_jac", [xs, a], [D]).map(N)  # (3xN, rxN) -> 2x3N
        self._sym = (xs, a, dv)
        self._curv_fns: dict[str, ca.Function] = {}  # built on first use (0.4 s on 32x32x16, r = 10)
        # stage weights q_i on ||x~_h,i - x~_ref||^2, i = 0..N
        self.q = np.full(N + 1, self.w_p / N)
        self.q[N] = self.w_terminal
        self.ru = self.w_u / N
        Az = self.c * np.tril(np.ones((N, N)))
        self.Az = Az
        self._qp = _make_qp(self.qpsol, N, Az)
        # a QP failure (e.g. qpOASES cycling) is retried once with daqp before giving up
        self._qp_backup = _make_qp("daqp", N, Az) if self.qpsol != "daqp" else None
        self._prev: np.ndarray | None = None  # normalised u of the last plan
        self._fresh = True  # no successful plan since setup / reset / a failure
        self.stats = {"plans": 0, "failures": 0, "multistart_runs": 0, "multistart_changed": 0,
                      "winner": {}, "iterations": []}

    # ------------------------------------------------------------- primitives
    def _curvature(self, kind: str) -> ca.Function:
        """Mapped lambda . d2(dv)/dx2 (3x3 per stage, ``kind="exact"``) or only d2/dz2 ("vertical")."""
        if kind not in self._curv_fns:
            xs, a, dv = self._sym
            lam = ca.SX.sym("lam", 2)
            if kind == "exact":
                out = ca.hessian(ca.dot(lam, dv), xs)[0]
            else:
                out = ca.jacobian(ca.jacobian(ca.dot(lam, dv), xs[2]), xs[2])
            self._curv_fns[kind] = ca.Function(f"curv_{kind}", [xs, a, lam], [out]).map(self.N)
        return self._curv_fns[kind]

    def _zbounds(self, z0: float) -> tuple[np.ndarray, np.ndarray]:
        """Bounds of z~_1..z~_N, relaxed (only if x0 is outside the band) to stay reachable."""
        i = np.arange(1, self.N + 1)
        lb = np.minimum(0.0, z0 + i * self.c)
        ub = np.maximum(1.0, z0 - i * self.c)
        return lb, ub

    def _feasible(self, u: np.ndarray, z0: float) -> np.ndarray:
        """Project an input sequence onto the constraints by clipping the altitude sequentially."""
        lb, ub = self._zbounds(z0)
        out = np.clip(np.asarray(u, float), -1.0, 1.0)
        zc = z0 + self.c * np.cumsum(out)
        if np.all(zc >= lb) and np.all(zc <= ub):  # the usual case: nothing to clip
            return out
        out = out.copy()
        z = z0
        for i in range(self.N):
            zn = min(max(z + self.c * out[i], lb[i]), ub[i])
            out[i] = (zn - z) / self.c
            z = zn
        return np.clip(out, -1.0, 1.0)

    def _rollout(self, x0n: np.ndarray, u: np.ndarray, A: np.ndarray) -> tuple[np.ndarray, float]:
        X = np.empty((3, self.N + 1))
        X[:, 0] = x0n
        X[:, 1:] = np.asarray(self._roll(x0n, u[None, :], A))
        e = X[:2] - self.target_n[:, None]
        cost = float(self.q @ np.sum(e * e, axis=0) + self.ru * (u @ u))
        return X, cost

    def _profile(self, name: str, z0: float) -> np.ndarray:
        val = {"hold": 0.0, "climb": 1.0, "descend": -1.0}[name]
        return self._feasible(np.full(self.N, val), z0)

    def _shifted(self, z0: float) -> np.ndarray | None:
        if self._prev is None:
            return None
        u = np.concatenate([self._prev[1:], self._prev[-1:]])
        return self._feasible(u, z0)

    def _qp_data(self, X: np.ndarray, u: np.ndarray, A: np.ndarray, hess: str):
        """Gradient and (convexified) Hessian of the condensed cost at (u, X)."""
        N, c = self.N, self.c
        D = np.asarray(self._jac(X[:, :N], A)).reshape(2, N, 3).transpose(1, 0, 2)  # (N, 2, 3)
        # sensitivities S[i] = d x~_i / d u~ (3, N), i = 0..N
        S = np.zeros((N + 1, 3, N))
        for i in range(N):
            S[i + 1, :2] = S[i, :2] + D[i] @ S[i]
            S[i + 1, 2] = S[i, 2]
            S[i + 1, 2, i] = c
        e = X[:2] - self.target_n[:, None]  # (2, N+1)
        Sh = S[:, :2, :]  # (N+1, 2, N)
        qs = np.sqrt(self.q)[:, None, None] * Sh
        grad = 2.0 * np.einsum("ikn,ik->n", Sh, (self.q[:, None] * e.T)) + 2.0 * self.ru * u
        Q2 = qs.reshape(2 * (N + 1), N)
        H = 2.0 * (Q2.T @ Q2) + 2.0 * self.ru * np.eye(N)
        if hess != "gauss-newton":
            # adjoint lambda_i = dJ/dx_i (3,), then the curvature of the dynamics
            lam = np.zeros((N + 1, 3))
            lam[N, :2] = 2.0 * self.q[N] * e[:, N]
            for i in range(N - 1, 0, -1):
                lam[i] = lam[i + 1]
                lam[i] += D[i].T @ lam[i + 1, :2]
                lam[i, :2] += 2.0 * self.q[i] * e[:, i]
            if hess == "exact":
                M = np.asarray(self._curvature("exact")(X[:, :N], A, lam[1:, :2].T)).reshape(3, N, 3).transpose(1, 0, 2)
                T = M[1:] @ S[1:N]  # (N-1, 3, N)
                H = H + S[1:N].reshape(-1, N).T @ T.reshape(-1, N)
            else:  # only d2v/dz2 (the layer structure); z-sensitivities are c * [j < i]
                m = np.asarray(self._curvature("vertical")(X[:, :N], A, lam[1:, :2].T)).ravel()
                Sz = S[1:N, 2, :]  # (N-1, N)
                H = H + Sz.T @ (m[1:, None] * Sz)
            H = 0.5 * (H + H.T)
            w, V = np.linalg.eigh(H)
            # eigenvalue clipping (tried: reflection, floors at the input weight: more iterations)
            floor = max(1e-8 * float(np.max(np.abs(w))), 1e-12)
            H = (V * np.maximum(w, floor)) @ V.T
            H = 0.5 * (H + H.T)
        return grad, H

    def _qp_step(self, X, u, A, z0, hess) -> tuple[np.ndarray | None, float, str]:
        grad, H = self._qp_data(X, u, A, hess)
        if not (np.all(np.isfinite(grad)) and np.all(np.isfinite(H))):
            return None, 0.0, "non-finite derivatives"
        lb, ub = self._zbounds(z0)
        zc = z0 + self.Az @ u
        args = dict(h=H, g=grad, a=self.Az, lba=lb - zc, uba=ub - zc, lbx=-1.0 - u, ubx=1.0 - u)
        status = "?"
        for qp in (self._qp, self._qp_backup):
            if qp is None:
                continue
            sol = qp(**args)
            st = qp.stats()
            du = np.asarray(sol["x"], float).ravel()
            if st.get("success", False) and np.all(np.isfinite(du)):
                return du, float(grad @ du), "ok"
            status = st.get("return_status", "?")
            self.stats["qp_failures"] = self.stats.get("qp_failures", 0) + 1
        return None, 0.0, f"QP failed ({status})"

    def _iterate(self, u0, x0n, A, max_iter, hess) -> _Solution:
        """Condensed SQP from u0 (made feasible); at most ``max_iter`` QP steps.

        Converged when the QP step is below ``tol`` (inf-norm, in u / u_max) or the cost stalls
        (relative decrease below 1e-10); Armijo backtracking (halving, >= 2^-10) on J.
        """
        z0 = float(x0n[2])
        u = self._feasible(u0, z0)
        X, f = self._rollout(x0n, u, A)
        hist = [f]
        if not math.isfinite(f):
            return _Solution(u, X, f, 0, "non-finite rollout", False, hist)
        it, status = 0, "max_iter"
        for it in range(1, max_iter + 1):
            du, slope, msg = self._qp_step(X, u, A, z0, hess)
            if du is None:
                return _Solution(u, X, f, it, msg, False, hist)
            step = float(np.max(np.abs(du)))
            if step < 1e-12 or slope >= 0.0:
                status = "converged"
                break
            alpha, accepted = 1.0, False
            for _ in range(11):
                un = np.clip(u + alpha * du, -1.0, 1.0)
                Xn, fn = self._rollout(x0n, un, A)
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
        return _Solution(u, X, f, it, status, True, hist)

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

    def _result(self, sol: _Solution, t_start: float, success: bool, message: str, info: dict) -> PlanResult:
        X = sol.X
        x = np.stack([X[0] * self.L, X[1] * self.L, self.z_min + self.Hz * X[2]], axis=1)
        return PlanResult(u=sol.u * self.u_max, x=x, success=success, solve_time_s=time.perf_counter() - t_start,
                          iterations=int(sol.iterations), cost=float(sol.cost), message=message, info=info)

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
            X, f = self._rollout(x0n, u, A)
            sol = _Solution(u, X, f, 0, message, False)
            self._prev = u
            return self._result(sol, t_start, False, message, {"fallback": True})
        except Exception as exc:  # last resort: hold, straight-line positions
            x = np.repeat(np.asarray(x0, float).reshape(1, 3), self.N + 1, axis=0)
            return PlanResult(u=np.zeros(self.N), x=x, success=False, solve_time_s=time.perf_counter() - t_start,
                              message=f"{message}; fallback failed: {exc}", info={"fallback": True})

    def _multistart(self, x0n, A, warm, max_iter, hess) -> tuple[_Solution, dict]:
        """Solve from the warm start (if any) and the cold altitude profiles; keep the best.

        (Screening the cold starts after a few iterations was tried and dropped: on the built-in
        Navier-Stokes wind a cold start needed 10-22 iterations before it beat the warm one.)
        """
        z0 = float(x0n[2])
        sols: dict[str, _Solution] = {}
        if warm is not None:
            sols["warm"] = self._iterate(warm, x0n, A, max_iter, hess)
        names = list(_PROFILES[: max(self.n_starts, 0)]) or (["hold"] if warm is None else [])
        for name in names:
            sols[name] = self._iterate(self._profile(name, z0), x0n, A, max_iter, hess)
        ok = {k: s for k, s in sols.items() if s.ok and math.isfinite(s.cost)}
        info = {"iterations_per_start": {k: s.iterations for k, s in sols.items()},
                "cost_per_start": {k: s.cost for k, s in sols.items()},
                "status_per_start": {k: s.status for k, s in sols.items()},
                "history_per_start": {k: s.history for k, s in sols.items()},
                "total_iterations": int(sum(s.iterations for s in sols.values()))}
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

    def plan(self, x0: np.ndarray, t: float, coeffs: np.ndarray) -> PlanResult:
        t_start = time.perf_counter()
        try:
            x0n = self._normalise(x0)
            A = self._coeff_matrix(coeffs)
            if not (np.all(np.isfinite(x0n)) and np.all(np.isfinite(A))):
                return self._fallback(x0, coeffs, t_start, "non-finite x0 or coeffs")
            with _single_thread_blas():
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

    def _solve(self, x0n, A) -> tuple[_Solution, dict]:  # pragma: no cover - abstract
        raise NotImplementedError


class SQPPlanner(_MPCBase):
    """Condensed SQP solved to convergence, warm-started, with multistart (module docstring).

    Parameters: ``horizon_h`` (h; N comes from the context), weights ``w_p``, ``w_u``,
    ``w_terminal`` (normalised cost, module docstring), ``n_starts`` cold altitude profiles
    (0..3 of hold, climb, descend), ``multistart_every`` (the cold starts run at the first
    plan, after a failure, and every k-th plan; 1 = every plan), ``max_iter`` SQP iterations
    per start, ``tol`` (QP step, in u / u_max) and ``tol_cost`` (relative cost decrease),
    ``hessian`` "exact" | "vertical" | "gauss-newton", ``qpsol`` a CasADi conic plugin for
    dense QPs (qpoases, daqp, proxqp, osqp), ``length_scale_km`` the horizontal unit,
    ``spline_degree`` of the wind interpolant.
    """

    def _solve(self, x0n, A):
        warm = self._shifted(float(x0n[2]))
        k = self.stats["plans"]
        cold = warm is None or self._fresh or self.multistart_every <= 1 or k % self.multistart_every == 0
        if cold:
            return self._multistart(x0n, A, warm, self.max_iter, self.hessian)
        sol = self._iterate(warm, x0n, A, self.max_iter, self.hessian)
        return sol, {"iterations_per_start": {"warm": sol.iterations}, "winner": "warm"}


class RTIPlanner(_MPCBase):
    """Real-time iteration (Diehl et al. 2005) on the condensed problem.

    First call (and after ``reset`` or a failed plan): a converged multistart SQP with the
    exact Hessian, as ``SQPPlanner``.
    Later calls: ONE Gauss-Newton QP step around the shifted previous solution, rolled out
    from the current x0 (in the condensed form the linearisation must include the new x0,
    so there is no separate preparation phase). The full step is taken when it lowers the
    cost, otherwise it is halved (Armijo, at most a few rollouts). Cheap globalisation: the
    rollout costs of the ``n_starts`` altitude profiles are compared with the RTI iterate and,
    if a profile is better, one GN step is taken from it instead (``stats['profile_switch']``).
    ``rti_iter`` > 1 does that many GN steps per call.
    """

    def __init__(
        self,
        horizon_h: float = 6.0,
        w_p: float = 1.0,
        w_u: float = 0.05,
        w_terminal: float = 2.0,
        rti_iter: int = 1,
        n_starts: int = 3,
        max_iter: int = 30,
        tol: float = 1e-3,
        tol_cost: float = 1e-4,
        hessian: str = "gauss-newton",
        qpsol: str = "qpoases",
        length_scale_km: float = 100.0,
        spline_degree: int = 3,
    ) -> None:
        super().__init__(horizon_h=horizon_h, w_p=w_p, w_u=w_u, w_terminal=w_terminal, n_starts=n_starts,
                         max_iter=max_iter, tol=tol, hessian=hessian, qpsol=qpsol, length_scale_km=length_scale_km,
                         spline_degree=spline_degree, tol_cost=tol_cost)
        self.rti_iter = int(rti_iter)

    def setup(self, context: PlanningContext, wind: WindInterpolant | None = None) -> None:
        super().setup(context, wind)
        self.stats["profile_switch"] = 0

    def _solve(self, x0n, A):
        z0 = float(x0n[2])
        warm = self._shifted(z0)
        if warm is None or self._fresh:  # first call, after reset or a failure: converge
            return self._multistart(x0n, A, warm, self.max_iter, "exact")
        sol = self._iterate(warm, x0n, A, self.rti_iter, self.hessian)
        winner = "warm"
        for name in _PROFILES[: max(self.n_starts, 0)]:
            u0 = self._profile(name, z0)
            _, f0 = self._rollout(x0n, u0, A)
            if math.isfinite(f0) and (not sol.ok or f0 < sol.cost):
                cand = self._iterate(u0, x0n, A, self.rti_iter, self.hessian)
                if cand.ok and (not sol.ok or cand.cost < sol.cost):
                    sol, winner = cand, name
        if winner != "warm":
            self.stats["profile_switch"] += 1
        return sol, {"winner": winner}
