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
``mapaccum`` over SX with the spline as one call node), the wind's B-spline coefficients for
its NumPy/compiled derivatives, and the QP solvers. Per iteration: rollout -> the wind's
Jacobian (and, for the exact Hessian, its second derivatives) at all N stages in one
vectorised pass (``WindInterpolant.derivatives``; the same spline, equal to CasADi's
derivatives to round-off) -> sensitivities dx_i/du as one banded triangular solve (the
forward recursion Sh_{i+1} = (I + D_h,i) Sh_i + D_z,i S_z,i is a unit lower block-bidiagonal
system) and the adjoint as the transposed solve -> gradient and Hessian;
``hessian="exact"`` adds the wind curvature to the Gauss-Newton part and clips eigenvalues
to keep the QP convex (skipped when a Cholesky test shows clipping would change nothing;
``"vertical"``: only d2v/dz2; ``"gauss-newton"``: none) -> QP in du (box |u~ + du| <= 1, the
altitude bounds as N cumulative-sum rows) -> Armijo backtracking on J (every iterate is
feasible: the constraints are linear). Converged when the QP step is < ``tol`` (inf-norm in
u / u_max) or the relative cost decrease < ``tol_cost``.

QP solvers (``qpsol``): "ipm" (default), a primal-dual interior-point method written for
this QP's structure (``_CumsumIPM``: the constraint matrix is a cumulative sum, never
formed), compiled when a C compiler is available (``romexp._native``), else NumPy; or a
CasADi conic plugin ("qpoases", "daqp", "proxqp", "osqp"), one solver instance per start
so that qpOASES hot-starts from the same start's previous working set. A failed QP is
retried once with daqp. Measured on the QPs of a 12 h closed loop (N = 72, recorded and
replayed, CPU per QP): qpOASES 4.2 ms (~80 working-set changes per QP: the horizon shifts
every plan, so the previous working set is a poor guess), daqp 1.9 ms, the NumPy IPM 1.8 ms
(~13 iterations), the compiled IPM 0.5 ms; optimal values agree to 1e-6 (relative).

Why not casadi ``nlpsol``: on the multiple-shooting form of the same NLP (N = 72, r = 10,
random smooth modes, cold start) sqpmethod took 80-250 ms per solve with the exact Hessian
(eigen-clip) and hpipm or qrqp, 0.2-4 s with qrqp/qpOASES on the raw indefinite Hessian,
failed with daqp/osqp; Gauss-Newton via ``hess_lag`` hit its iteration limit; IPOPT took
60-120 ms. The condensed SQP solves those problems in tens of ms, the warm-started ones
of a closed loop in ~30 ms (N = 36) and ~100 ms (N = 72) of CPU (before the derivative, banded
and QP speed-ups above: ~2-3 ms per exact-Hessian iteration at N = 72 now).

Local minima: the problem chooses a wind layer, so it is nonconvex. ``SQPPlanner`` solves
from the shifted previous plan (warm start) and, at the first plan and every
``multistart_every``-th plan, also from ``n_starts`` altitude profiles (hold, climb to the
top, descend to the bottom, each at full rate) and ``n_levels`` level profiles (full rate to
the altitude k / (n_levels + 1) of the band, then hold), solved to convergence (with
``n_screen`` > 0, the periodic re-checks solve only the n_screen cold starts whose rollout
cost is lowest; the first plan, with no warm start, always solves them all), keeping the
lowest cost; ``planner.stats`` counts how often a cold start won (``multistart_changed`` of
``multistart_runs``). Between multistarts the warm start alone is solved, with at most
``warm_max_iter`` iterations (None: ``max_iter``): the next plans continue from it, so
iterations are spread over the sampling instants as in RTI. ``RTIPlanner``: see its docstring.

``plan`` never raises: on any failure (non-finite forecast, QP failure, wrong shapes) it
returns ``success=False`` with the shifted previous plan (or u = 0), rolled out with the
non-finite coefficients replaced by 0 (the mean wind), so the closed loop can continue.
BLAS is limited to one thread inside ``plan`` (threadpoolctl): multi-threaded OpenBLAS on
these small matrices was 100x slower on shared cores. (Entering the limit costs ~0.5 ms; the
closed loop holds it for the whole run, and a nested ``plan`` then skips it.)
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
from scipy.linalg.lapack import dpotrf as _dpotrf
from scipy.linalg.lapack import dpotrs as _dpotrs
from scipy.linalg.lapack import dtbtrs as _lapack_dtbtrs

from romexp.conventions import HOUR, KM
from romexp.interfaces import PlanningContext, PlanResult
from romexp.planners.wind import WindInterpolant

_PROFILES = ("hold", "climb", "descend")
_HESSIANS = ("exact", "vertical", "gauss-newton")
_BLAS_CONTROLLER = None


_BLAS_DEPTH = 0


@contextlib.contextmanager
def _single_thread_blas():
    """Context limiting BLAS to one thread (multi-threaded OpenBLAS on these 72x72 matrices is
    100x slower than serial when cores are shared: eigh took 150 ms instead of 0.5 ms).

    Re-entrant and cheap when nested: entering threadpoolctl's limit costs ~0.5 ms, so the
    closed loop holds it once for the whole run and each ``plan`` inside it skips it.
    """
    global _BLAS_CONTROLLER, _BLAS_DEPTH
    if _BLAS_DEPTH > 0:
        _BLAS_DEPTH += 1
        try:
            yield
        finally:
            _BLAS_DEPTH -= 1
        return
    ctx = contextlib.nullcontext()
    try:
        if _BLAS_CONTROLLER is None:
            from threadpoolctl import ThreadpoolController

            _BLAS_CONTROLLER = ThreadpoolController()
        ctx = _BLAS_CONTROLLER.limit(limits=1, user_api="blas")
    except Exception:  # threadpoolctl missing: run as is
        pass
    with ctx:
        _BLAS_DEPTH += 1
        try:
            yield
        finally:
            _BLAS_DEPTH -= 1


def _convexify(H: np.ndarray) -> np.ndarray:
    """Clip the eigenvalues of the symmetric H at max(1e-8 max|w|, 1e-12) (keeps the QP convex).

    When H - f I is already positive definite for f = max(1e-8 ||H||_F, 1e-12) >= the floor,
    the clipping would change nothing, so a Cholesky test (~20x cheaper than ``eigh``) returns
    H as it is.
    (Tried instead of clipping: reflection, floors at the input weight: more iterations.)
    """
    f = max(1e-8 * float(np.linalg.norm(H)), 1e-12)
    try:
        np.linalg.cholesky(H - f * np.eye(H.shape[0]))
        return H
    except np.linalg.LinAlgError:
        pass
    w, V = np.linalg.eigh(H)
    floor = max(1e-8 * float(np.max(np.abs(w))), 1e-12)
    H = (V * np.maximum(w, floor)) @ V.T
    return 0.5 * (H + H.T)


def _dtbtrs(ab, b, lower, trans, unitdiag):
    x, info = _lapack_dtbtrs(ab, b, uplo="L" if lower else "U", trans="T" if trans else "N",
                             diag="U" if unitdiag else "N")
    return x, info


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


class _CumsumIPM:
    """Dense primal-dual interior-point QP solver (Mehrotra predictor-corrector) for the
    condensed problem's own structure (``qpsol="ipm"``):

        min 1/2 d'Hd + g'd   s.t.   lbx <= d <= ubx,   lba <= c cumsum(d) <= uba

    i.e. G d <= h with G = [I; -I; A; -A], A = c x (lower-triangular ones). A is never formed:
    A d is a cumulative sum, A'y a reversed one, and A' diag(w) A = c^2 W[max(i, j)] with W the
    reversed cumulative sum of w, so each iteration is one N x N matrix assembly, one Cholesky
    (LAPACK dpotrf) and two solves: ~12 iterations from a cold start whatever the active set,
    where qpOASES' active-set hot start took ~80 working-set changes per QP in the closed loop
    (the horizon shifts by one step per plan, so the old working set is a poor guess).
    Converged when the primal residual is below ``tol`` (relative to 1 + |h|) and either
    mu <= 1e-2 tol with the dual residual below tol (relative to 1 + |g|), or mu <= 1e-4 tol with
    the dual residual below 100 tol (clipped Hessians have condition numbers up to 1e8, which
    limits the attainable dual residual). Same call convention as a CasADi conic Function
    (keywords h, g, a, lba, uba, lbx, ubx; ``a`` is ignored: it is c x tril(ones)) and
    ``stats()``, so it drops in for the conic plugins. The same algorithm runs compiled
    (``romexp._native``, ~0.5 ms per QP at N = 72) when a C compiler is available, else in
    NumPy (``solve``, ~1.8 ms; the reference the tests compare the compiled one with).
    """

    def __init__(self, N: int, c: float, tol: float = 1e-8, max_iter: int = 50, native: bool = True):
        from romexp import _native

        self.N, self.c, self.tol, self.max_iter = int(N), float(c), float(tol), int(max_iter)
        self._lib = _native.lib() if native else None
        self._work = _native.ipm_workspace(self.N) if self._lib is not None else None
        self._work_ptr = _native.ptr(self._work) if self._work is not None else None
        i = np.arange(self.N)
        self._imax = np.maximum.outer(i, i)
        self._diag = np.diag_indices(self.N)
        self._sign = np.array([1.0, -1.0, 1.0, -1.0])[:, None]
        self._stats: dict = {}

    def stats(self) -> dict:
        return self._stats

    def __call__(self, h, g, lba, uba, lbx, ubx, a=None) -> dict:
        args = [np.ascontiguousarray(h, dtype=float)] + [np.ascontiguousarray(np.ravel(v), dtype=float)
                                                         for v in (g, lbx, ubx, lba, uba)]
        if self._lib is not None:
            from romexp._native import ptr

            x = np.empty(self.N)
            ret = self._lib.cumsum_ipm(self.N, self.c, *(ptr(v) for v in args), self.tol, self.max_iter, ptr(x),
                                       self._work_ptr)
            it, ok = abs(int(ret)), ret > 0
        else:
            x, it, ok = self.solve(*args)
        self._stats = {"success": bool(ok), "iter_count": it,
                       "return_status": "converged" if ok else "not converged"}
        return {"x": x}

    def solve(self, H, g, lx, ux, la, ua) -> tuple[np.ndarray, int, bool]:
        N, c, sign, tol = self.N, self.c, self._sign, self.tol
        hv = np.stack([ux, -lx, ua, -la])  # (4, N)
        m = 4 * N

        def Gx(x):
            ax = c * np.cumsum(x)
            return sign * np.stack([x, x, ax, ax])

        def Gt(v):
            y = v[2] - v[3]
            return v[0] - v[1] + c * np.cumsum(y[::-1])[::-1]

        def alpha(v, dv):  # largest step in (0, 1] keeping v + alpha dv >= 0 (v > 0)
            r = float((-dv / v).max())
            return 1.0 if r <= 1.0 else 1.0 / r

        x = np.zeros(N)
        s = np.maximum(hv, 1.0)  # infeasible start, s, z > 0
        z = np.ones((4, N))
        hn = tol * (1.0 + float(np.abs(hv).max()))
        gn = tol * (1.0 + float(np.abs(g).max()))
        if not (np.all(np.isfinite(hv)) and np.all(np.isfinite(g)) and np.all(np.isfinite(H))):
            return x, 0, False
        for it in range(1, self.max_iter + 1):
            rd = H @ x + g + Gt(z)
            rp = Gx(x) + s - hv
            mu = float(np.vdot(s, z)) / m
            erd, erp = float(np.abs(rd).max()), float(np.abs(rp).max())
            if erp <= hn and ((mu <= 1e-2 * tol and erd <= gn) or (mu <= 1e-4 * tol and erd <= 100 * gn)):
                return x, it, True
            d = z / s
            w = d[2] + d[3]
            M = H + (c * c) * np.cumsum(w[::-1])[::-1][self._imax]
            M[self._diag] += d[0] + d[1]
            L, info = _dpotrf(M, lower=1, clean=0, overwrite_a=0)
            if info != 0:  # ill-conditioned near the solution: regularise once
                M[self._diag] += 1e-10 * float(np.max(np.diag(M)))
                L, info = _dpotrf(M, lower=1, clean=0, overwrite_a=1)
                if info != 0:
                    return x, it, bool(mu <= 1e3 * tol and erd <= 1e3 * gn and erp <= 1e3 * hn)
            zrp = z * rp
            sz = s * z

            def newton(r3):
                t = (r3 + zrp) / s
                dx = _dpotrs(L, -rd - Gt(t), lower=1)[0]
                gdx = Gx(dx)
                return dx, -rp - gdx, t + d * gdx

            dx, ds, dz = newton(-sz)  # affine scaling (predictor)
            ap, ad = alpha(s, ds), alpha(z, dz)
            mu_aff = float(np.vdot(s + ap * ds, z + ad * dz)) / m
            sigma = (mu_aff / mu) ** 3
            dx, ds, dz = newton(sigma * mu - sz - ds * dz)  # centring + Mehrotra corrector
            ap, ad = 0.99 * alpha(s, ds), 0.99 * alpha(z, dz)
            x = x + ap * dx
            s = s + ap * ds
            z = z + ad * dz
        return x, self.max_iter, False


def _make_qp(solver: str, N: int, Az: np.ndarray):
    if solver == "ipm":
        return _CumsumIPM(N, float(Az[0, 0]))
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
        n_levels: int = 0,
        n_screen: int = 0,
        warm_max_iter: int | None = None,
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
        self.n_levels = int(n_levels)
        self.n_screen = int(n_screen)
        self.warm_max_iter = None if warm_max_iter is None else int(warm_max_iter)
        for key in ("n_levels", "n_screen"):
            if getattr(self, key) < 0:
                raise ValueError(f"{key} must be >= 0, got {getattr(self, key)}")
        if self.warm_max_iter is not None and self.warm_max_iter < 1:
            raise ValueError(f"warm_max_iter must be >= 1 or None, got {warm_max_iter!r}")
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
        self._sym = (xs, a, dv)
        self._casadi_fns: dict[str, ca.Function] = {}  # CasADi derivative references, built on demand
        self._scale = np.array([L, L, Hz])  # d pos / d x~
        self._dm_cache: tuple | None = None
        # stage weights q_i on ||x~_h,i - x~_ref||^2, i = 0..N
        self.q = np.full(N + 1, self.w_p / N)
        self.q[N] = self.w_terminal
        self.ru = self.w_u / N
        self._Hu = 2.0 * self.ru * np.eye(N)
        self._Sz = self.c * np.tri(N + 1, N, -1)  # S_z[i, j] = d z~_i / d u~_j = c [j < i]
        Az = self.c * np.tril(np.ones((N, N)))
        self.Az = Az
        self._qp = _make_qp(self.qpsol, N, Az)
        # one QP solver per start: qpOASES hot-starts from its previous working set, which is a
        # good guess only for the same start's next iteration (or next plan), not another's
        self._qps: dict[str, ca.Function] = {"warm": self._qp}
        # a QP failure (e.g. qpOASES cycling) is retried once with daqp before giving up
        self._qp_backup = _make_qp("daqp", N, Az) if self.qpsol != "daqp" else None
        self._prev: np.ndarray | None = None  # normalised u of the last plan
        self._fresh = True  # no successful plan since setup / reset / a failure
        self.stats = {"plans": 0, "failures": 0, "multistart_runs": 0, "multistart_changed": 0,
                      "winner": {}, "iterations": []}

    # ------------------------------------------------------------- primitives
    def _casadi_jacobian(self) -> ca.Function:
        """Mapped CasADi stage Jacobian d(dv)/dx~ (2x3 per stage): the reference the NumPy path
        (``_stage_derivatives``) is tested against; not used when planning."""
        if "jac" not in self._casadi_fns:
            xs, a, dv = self._sym
            self._casadi_fns["jac"] = ca.Function("wind_jac", [xs, a], [ca.jacobian(dv, xs)]).map(self.N)
        return self._casadi_fns["jac"]

    def _curvature(self, kind: str) -> ca.Function:
        """Mapped CasADi lambda . d2(dv)/dx2 (3x3 per stage, ``kind="exact"``) or only d2/dz2
        ("vertical"): the reference of ``_stage_derivatives``; not used when planning."""
        if kind not in self._casadi_fns:
            xs, a, dv = self._sym
            lam = ca.SX.sym("lam", 2)
            if kind == "exact":
                out = ca.hessian(ca.dot(lam, dv), xs)[0]
            else:
                out = ca.jacobian(ca.jacobian(ca.dot(lam, dv), xs[2]), xs[2])
            self._casadi_fns[kind] = ca.Function(f"curv_{kind}", [xs, a, lam], [out]).map(self.N)
        return self._casadi_fns[kind]

    def _stage_derivatives(self, X: np.ndarray, A: np.ndarray, order: int):
        """D (N, 2, 3) = d(dv)/dx~ at the stages X[:, :N], and (order 2) the second derivatives
        W (N, 2, 3, 3) = d2(dv)/dx~2, from the NumPy B-spline evaluation (``WindInterpolant.
        derivatives``; the same spline as the CasADi rollout, agreeing to round-off)."""
        N = self.N
        pos = np.empty((N, 3))
        pos[:, 0] = self.L * X[0, :N]
        pos[:, 1] = self.L * X[1, :N]
        pos[:, 2] = self.z_min + self.Hz * X[2, :N]
        ext = np.empty((N, self.r + 1))
        ext[:, 0] = 1.0
        ext[:, 1:] = A.T
        _, J, H = self.wind.derivatives(pos, ext, order)
        g = self.dt / self.L
        sc = self._scale
        D = (g * sc) * J
        W = None if H is None else (g * sc[:, None] * sc[None, :]) * H
        return D, W

    def _dm(self, A: np.ndarray) -> ca.DM:
        """CasADi copy of the coefficient matrix, converted once per plan (the conversion costs
        as much as a short rollout)."""
        c = self._dm_cache
        if c is None or c[0] is not A:
            c = (A, ca.DM(A))
            self._dm_cache = c
        return c[1]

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
        if zc.min() >= lb.min() - 1e-12 and zc.max() <= ub.max() + 1e-12 and np.all(zc >= lb - 1e-12) \
                and np.all(zc <= ub + 1e-12):  # the usual case: nothing to clip (round-off tolerated)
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
        X[:, 1:] = np.asarray(self._roll(x0n, u[None, :], self._dm(A)))
        e = X[:2] - self.target_n[:, None]
        cost = float(self.q @ np.sum(e * e, axis=0) + self.ru * (u @ u))
        return X, cost

    def _profile(self, name: str, z0: float) -> np.ndarray:
        """Cold start ``name``: hold; climb / descend at full rate (to the band's edge, then hold);
        ``levelk``: full rate to the altitude k / (n_levels + 1) of the band, then hold."""
        if name == "hold":
            return self._feasible(np.zeros(self.N), z0)
        zl = {"climb": 1.0, "descend": 0.0}.get(name)
        if zl is None:
            zl = int(name[5:]) / (self.n_levels + 1)
        # closed form of the sequentially clipped full-rate profile (from outside the band it
        # returns into it at full rate, which the relaxed bounds allow)
        steps = np.clip(abs(zl - z0) / self.c - np.arange(self.N), 0.0, 1.0)
        return self._feasible(np.sign(zl - z0) * steps, z0)

    def _cold_names(self) -> list[str]:
        """The cold starts: the first ``n_starts`` of hold, climb, descend, then ``n_levels``
        level profiles (full rate to the altitude k / (n_levels + 1) of the band, then hold)."""
        return list(_PROFILES[: max(self.n_starts, 0)]) + [f"level{k}" for k in range(1, self.n_levels + 1)]

    def _shifted(self, z0: float) -> np.ndarray | None:
        if self._prev is None:
            return None
        u = np.concatenate([self._prev[1:], self._prev[-1:]])
        return self._feasible(u, z0)

    def _qp_data(self, X: np.ndarray, u: np.ndarray, A: np.ndarray, hess: str):
        """Gradient and (convexified) Hessian of the condensed cost at (u, X)."""
        N, c = self.N, self.c
        D, Wc = self._stage_derivatives(X, A, 1 if hess == "gauss-newton" else 2)
        # sensitivities S[i] = d x~_i / d u~ (3, N), i = 0..N. Vertical: S_z[i, j] = c [j < i].
        # Horizontal: Sh[i+1] = Phi_i Sh[i] + D_z[i] S_z[i]^T, Phi_i = I + D_h[i], Sh[0] = 0: a
        # unit lower block-bidiagonal system in (Sh[1]; ..; Sh[N]), solved in one banded
        # triangular solve (LAPACK dtbtrs: forward substitution, the same arithmetic as a loop).
        band = self._band(D)
        Sz = self._Sz
        rhs = (D[:, :, 2:3] * Sz[:N, None, :]).reshape(2 * N, N)
        Sh, info = _dtbtrs(band, rhs, lower=1, trans=0, unitdiag=1)
        Sh = np.concatenate([np.zeros((1, 2, N)), Sh.reshape(N, 2, N)], axis=0)  # (N+1, 2, N)
        e = X[:2] - self.target_n[:, None]  # (2, N+1)
        ge = 2.0 * (self.q[:, None] * e.T)  # dJ/dx~_h,i  (N+1, 2)
        grad = np.einsum("ikn,ik->n", Sh, ge) + 2.0 * self.ru * u
        Q2 = (np.sqrt(self.q)[:, None, None] * Sh).reshape(2 * (N + 1), N)
        H = 2.0 * (Q2.T @ Q2) + self._Hu
        if hess != "gauss-newton":
            # adjoint lambda_h,i = dJ/dx~_h,i (i = 1..N): lambda_i = ge_i + Phi_i^T lambda_{i+1},
            # the transposed system (only the horizontal part enters the curvature)
            lam, info2 = _dtbtrs(band, ge[1:].reshape(2 * N, 1), lower=1, trans=1, unitdiag=1)
            lam = lam.reshape(N, 2)  # lambda_1..lambda_N
            S = np.empty((N - 1, 3, N))
            S[:, :2] = Sh[1:N]
            S[:, 2] = Sz[1:N]
            if hess == "exact":
                M = np.einsum("nc,ncpq->npq", lam[1:], Wc[1:])  # M_i = lambda_{i+1} . d2 dv_i / dx~2, i >= 1
                T = M @ S  # (N-1, 3, N)
                H = H + S.reshape(-1, N).T @ T.reshape(-1, N)
            else:  # only d2v/dz2 (the layer structure)
                m = np.einsum("nc,nc->n", lam[1:], Wc[1:, :, 2, 2])
                H = H + Sz[1:N].T @ (m[:, None] * Sz[1:N])
            H = 0.5 * (H + H.T)
            H = _convexify(H)
        return grad, H

    def _band(self, D: np.ndarray) -> np.ndarray:
        """LAPACK lower band storage (kd = 3) of the unit lower block-bidiagonal matrix with
        blocks -Phi_i = -(I + D_h[i]) below the diagonal (rows of block i+1, columns of block i)."""
        N = self.N
        band = np.zeros((4, 2 * N))
        band[0] = 1.0
        Ph = D[1:, :, :2]  # Phi_i - I for i = 1..N-1 (Phi_0 multiplies Sh[0] = 0)
        band[2, 0:2 * N - 2:2] = -(1.0 + Ph[:, 0, 0])
        band[2, 1:2 * N - 2:2] = -(1.0 + Ph[:, 1, 1])
        band[3, 0:2 * N - 2:2] = -Ph[:, 1, 0]
        band[1, 1:2 * N - 2:2] = -Ph[:, 0, 1]
        return band

    def _qp_for(self, slot: str) -> ca.Function:
        qp = self._qps.get(slot)
        if qp is None:
            qp = self._qps[slot] = _make_qp(self.qpsol, self.N, self.Az)
        return qp

    def _qp_step(self, X, u, A, z0, hess, slot: str = "warm") -> tuple[np.ndarray | None, float, str]:
        grad, H = self._qp_data(X, u, A, hess)
        if not (np.all(np.isfinite(grad)) and np.all(np.isfinite(H))):
            return None, 0.0, "non-finite derivatives"
        lb, ub = self._zbounds(z0)
        zc = z0 + self.Az @ u
        args = dict(h=H, g=grad, a=self.Az, lba=lb - zc, uba=ub - zc, lbx=-1.0 - u, ubx=1.0 - u)
        status = "?"
        for qp in (self._qp_for(slot), self._qp_backup):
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

    def _iterate(self, u0, x0n, A, max_iter, hess, slot: str = "warm") -> _Solution:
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
            du, slope, msg = self._qp_step(X, u, A, z0, hess, slot)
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
        names = self._cold_names() or (["hold"] if warm is None else [])
        starts = {name: self._profile(name, z0) for name in names}
        screened = {}
        if warm is not None and 0 < self.n_screen < len(starts):
            # periodic re-check: only the n_screen cold starts of lowest rollout cost (the first
            # plan, or one after a failure, has no warm start and solves them all)
            screened = {name: self._rollout(x0n, u0, A)[1] for name, u0 in starts.items()}
            keep = sorted(screened, key=lambda k: screened[k] if math.isfinite(screened[k]) else math.inf)
            starts = {name: starts[name] for name in keep[: self.n_screen]}
        for name, u0 in starts.items():
            sols[name] = self._iterate(u0, x0n, A, max_iter, hess, name)
        ok = {k: s for k, s in sols.items() if s.ok and math.isfinite(s.cost)}
        info = {"iterations_per_start": {k: s.iterations for k, s in sols.items()},
                "cost_per_start": {k: s.cost for k, s in sols.items()},
                "status_per_start": {k: s.status for k, s in sols.items()},
                "history_per_start": {k: s.history for k, s in sols.items()},
                "total_iterations": int(sum(s.iterations for s in sols.values()))}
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
    (0..3 of hold, climb, descend) and ``n_levels`` level profiles, ``multistart_every`` (the
    cold starts run at the first plan, after a failure, and every k-th plan; 1 = every plan),
    ``n_screen`` (> 0: the periodic multistarts solve only that many cold starts, those of
    lowest rollout cost), ``max_iter`` SQP iterations per start, ``warm_max_iter`` those of the
    warm-only plans in between (None = max_iter), ``tol`` (QP step, in u / u_max) and
    ``tol_cost`` (relative cost decrease), ``hessian`` "exact" | "vertical" | "gauss-newton",
    ``qpsol`` "ipm" or a CasADi conic plugin for dense QPs (qpoases, daqp, proxqp, osqp),
    ``length_scale_km`` the horizontal unit, ``spline_degree`` of the wind interpolant.

    Defaults (= romexp/conf/planner/sqp.yaml), chosen by the closed-loop cost J_cl against a
    reference that solves every plan to convergence from 9 starts (``benchmarks/bench.py
    --study``; 5 seeds of the default scenario, built-in data): Gauss-Newton Hessian, 3
    profiles + 5 levels screened to 2 at the hourly re-checks, warm plans capped at 4
    iterations, the IPM QP. J_cl / J_ref = 1.018 at 6 h (1.2 s per 24 h loop) and 1.013 at
    12 h (2.6 s), against 1.028 and 2.9 s at 6 h for the former exact-Hessian qpOASES
    configuration (3 profiles, converged warm plans); TWR50 0.861 in both.
    """

    def __init__(
        self,
        horizon_h: float = 6.0,
        w_p: float = 1.0,
        w_u: float = 0.05,
        w_terminal: float = 2.0,
        n_starts: int = 3,
        max_iter: int = 30,
        tol: float = 1e-3,
        hessian: str = "gauss-newton",
        qpsol: str = "ipm",
        length_scale_km: float = 100.0,
        spline_degree: int = 3,
        multistart_every: int = 6,
        tol_cost: float = 1e-4,
        n_levels: int = 5,
        n_screen: int = 2,
        warm_max_iter: int | None = 4,
    ) -> None:
        super().__init__(horizon_h=horizon_h, w_p=w_p, w_u=w_u, w_terminal=w_terminal, n_starts=n_starts,
                         max_iter=max_iter, tol=tol, hessian=hessian, qpsol=qpsol, length_scale_km=length_scale_km,
                         spline_degree=spline_degree, multistart_every=multistart_every, tol_cost=tol_cost,
                         n_levels=n_levels, n_screen=n_screen, warm_max_iter=warm_max_iter)

    def _solve(self, x0n, A):
        warm = self._shifted(float(x0n[2]))
        k = self.stats["plans"]
        cold = warm is None or self._fresh or self.multistart_every <= 1 or k % self.multistart_every == 0
        if cold:
            return self._multistart(x0n, A, warm, self.max_iter, self.hessian)
        it = self.max_iter if self.warm_max_iter is None else self.warm_max_iter
        sol = self._iterate(warm, x0n, A, it, self.hessian)
        return sol, {"iterations_per_start": {"warm": sol.iterations}, "winner": "warm"}


class RTIPlanner(_MPCBase):
    """Real-time iteration (Diehl et al. 2005) on the condensed problem.

    First call (and after ``reset`` or a failed plan): a converged multistart SQP (at most
    ``max_iter`` iterations per start, Hessian ``first_hessian``, default exact), as ``SQPPlanner``.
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
        qpsol: str = "ipm",
        length_scale_km: float = 100.0,
        spline_degree: int = 3,
        n_levels: int = 0,
        first_hessian: str = "exact",
    ) -> None:
        super().__init__(horizon_h=horizon_h, w_p=w_p, w_u=w_u, w_terminal=w_terminal, n_starts=n_starts,
                         max_iter=max_iter, tol=tol, hessian=hessian, qpsol=qpsol, length_scale_km=length_scale_km,
                         spline_degree=spline_degree, tol_cost=tol_cost, n_levels=n_levels)
        self.rti_iter = int(rti_iter)
        self.first_hessian = str(first_hessian)
        if self.first_hessian not in _HESSIANS:
            raise ValueError(f"first_hessian must be one of {_HESSIANS}, got {first_hessian!r}")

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
        for name in self._cold_names():
            u0 = self._profile(name, z0)
            _, f0 = self._rollout(x0n, u0, A)
            if math.isfinite(f0) and (not sol.ok or f0 < sol.cost):
                cand = self._iterate(u0, x0n, A, self.rti_iter, self.hessian, name)
                if cand.ok and (not sol.ok or cand.cost < sol.cost):
                    sol, winner = cand, name
        if winner != "warm":
            self.stats["profile_switch"] += 1
        return sol, {"winner": winner}
