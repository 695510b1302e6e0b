"""The condensed MPC problem: scaled rollout, cost, derivatives, constraints and cold starts.

Scaled problem (what the solver sees; seed paper eqs. agentdyn, discrete, MPCopt, stagecost):
    x~ = (x / L, y / L, (z - z_min) / (z_max - z_min)),   u~ = u / u_max in [-1, 1]
    x~_{i+1} = x~_i + (dt / L) [v_pred(x_i, a_i); 0] + [0; 0; c u~_i],  c = dt u_max / (z_max - z_min)
    J(u~) = sum_{i=0..N} q_i ||x~_h,i - x~_ref||^2 + r_u ||u~||^2,  q_i = w_p / N (i < N), q_N = w_terminal,
            r_u = w_u / N;   0 <= z~_i <= 1 (i = 1..N, relaxed when x0 is outside the band).
The altitude is linear in the inputs, z~_i = z~_0 + c sum_{j<i} u~_j, so the problem is
condensed onto the N inputs: the sensitivities S_i = dx~_i/du~ follow the forward recursion
    Sh_{i+1} = (I + D_h,i) Sh_i + D_z,i S_z,i,   Sh_0 = 0,   S_z[i, j] = c [j < i],
(D_i = d(dv_i)/dx~ the stage Jacobian of the wind displacement), a unit lower block-bidiagonal
system solved in one banded triangular solve (LAPACK dtbtrs); the adjoint
lambda_i = dJ/dx~_h,i + (I + D_h,i)' lambda_{i+1} is the transposed solve. Then
    grad = sum_i Sh_i' dJ/dx~_h,i + 2 r_u u~,    H_GN = 2 sum_i q_i Sh_i' Sh_i + 2 r_u I,
and ``hessian="exact"`` adds sum_i S_i' (lambda_{i+1} . d2 dv_i/dx~2) S_i ("vertical": only
the d2/dz~2 term), eigenvalue-clipped by ``convexify`` to keep the QP convex.
The rollout is a CasADi ``mapaccum`` over the spline (one call node); the derivatives come from
the NumPy/compiled B-spline (``WindInterpolant.derivatives``), equal to CasADi's to round-off.

Cost ``"twr"`` (``romexp.planners.costs``): ||x~_h,i - x~_ref||^2 becomes the smoothed time outside
the radius l(e_i) = sigma((d - R) / s) + w_shape (s / L) softplus((d - R) / s) with the TWR weights
q_0 = 0, q_i = 1 / N, q_N = 1 / N + w_terminal; then dJ/dx~_h,i = q_i dl/de and the Gauss-Newton
Hessian is the generalised one, sum_i q_i Sh_i' [d2l/de2]_+ Sh_i (the stage curvature of l with
its eigenvalues clipped at 0); "exact" and "vertical" use d2l/de2 itself (then ``convexify``).

Actuator (``romexp.sim.actuator``; ``None`` or the symmetric |u| <= u_max: the closed forms
above, unchanged): the input bounds depend on the altitude, lo(z_i) / u_max <= u~_i <= hi(z_i) /
u_max with z_i the altitude the input is applied from. The SQP's QP keeps the box + cumsum form
with the box frozen at the iterate's altitudes (``qp_bounds``); ``feasible`` projects by one
forward sweep (clip u~_i to the bounds at z_i, clip z_{i+1} into the relaxed band, advance),
the cold profiles are sweeps at the actuator's rate (``profile``). A discrete actuator is planned
as its continuous relaxation in [lo(z), hi(z)] (the loop maps to the nearest command).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from scipy.linalg.lapack import dtbtrs

from romexp.planners.costs import COSTS, StationCost, twr_terms
from romexp.planners.wind import WindInterpolant
from romexp.sim.actuator import Symmetric

PROFILES = ("hold", "climb", "descend")
HESSIANS = ("exact", "vertical", "gauss-newton")


def convexify(H: np.ndarray) -> np.ndarray:
    """Clip the eigenvalues of the symmetric H at max(1e-8 max|w|, 1e-12) (keeps the QP convex).

    When H - f I is already positive definite for f = max(1e-8 ||H||_F, 1e-12) >= the floor,
    the clipping would change nothing, so a Cholesky test (~20x cheaper than ``eigh``) returns
    H as it is. (Tried instead of clipping: reflection, floors at the input weight: more
    iterations.)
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


def sensitivity_band(D: np.ndarray) -> np.ndarray:
    """LAPACK lower band storage (kd = 3) of the unit lower block-bidiagonal matrix of the
    sensitivity recursion, blocks -(I + D_h,i) below the diagonal (D (N, 2, 3))."""
    N = D.shape[0]
    band = np.zeros((4, 2 * N))
    band[0] = 1.0
    Ph = D[1:, :, :2]  # Phi_i - I for i = 1..N-1 (Phi_0 multiplies Sh_0 = 0)
    band[2, 0 : 2 * N - 2 : 2] = -(1.0 + Ph[:, 0, 0])
    band[2, 1 : 2 * N - 2 : 2] = -(1.0 + Ph[:, 1, 1])
    band[3, 0 : 2 * N - 2 : 2] = -Ph[:, 1, 0]
    band[1, 1 : 2 * N - 2 : 2] = -Ph[:, 0, 1]
    return band


def _banded_solve(band: np.ndarray, rhs: np.ndarray, trans: bool) -> np.ndarray:
    x, info = dtbtrs(band, rhs, uplo="L", trans="T" if trans else "N", diag="U")
    if info != 0:  # unit diagonal: only a wrong argument can fail
        raise RuntimeError(f"dtbtrs failed (info={info})")
    return x


class CondensedProblem:
    """The scaled, condensed problem of one planner set-up (shapes fixed: N inputs, r modes).

    Built once; x0, the target-independent coefficients A (r, N) and u are plain inputs.
    """

    def __init__(
        self,
        wind: WindInterpolant,
        N: int,
        dt: float,
        z_min: float,
        z_max: float,
        u_max: float,
        target_xy: np.ndarray,
        length_scale: float,
        w_p: float,
        w_u: float,
        w_terminal: float,
        cost: str = "quadratic",
        radius: float = 5e4,
        smooth: float = 1e4,
        w_shape: float = 0.1,
        actuator=None,
    ) -> None:
        self.wind, self.N, self.dt = wind, int(N), float(dt)
        self.z_min, self.u_max = float(z_min), float(u_max)
        self.L = L = float(length_scale)
        self.Hz = Hz = float(z_max) - self.z_min
        self.c = self.dt * self.u_max / Hz  # normalised climb per step at full rate
        self.r = r = wind.n_modes
        self.target_n = np.asarray(target_xy, float)[:2] / L
        N = self.N
        xs, us, a = ca.SX.sym("x", 3), ca.SX.sym("u"), ca.SX.sym("a", r)
        pos = ca.vertcat(L * xs[0], L * xs[1], self.z_min + Hz * xs[2])
        dv = (self.dt / L) * wind.function(pos, a)  # normalised horizontal displacement per step
        step = ca.Function("step", [xs, us, a], [xs + ca.vertcat(dv, self.c * us)])
        self._roll = step.mapaccum("roll", N)  # (x0, U 1xN, A rxN) -> X 3xN (x_1..x_N)
        self._scale = np.array([L, L, Hz])  # d pos / d x~
        self._dm_cache: tuple | None = None
        if cost not in COSTS:
            raise ValueError(f"cost={cost!r}: one of {', '.join(COSTS)}")
        self.kind = cost
        if cost == "quadratic":
            self.q = np.full(N + 1, float(w_p) / N)  # weights of ||x~_h,i - x~_ref||^2, i = 0..N
            self.q[N] = float(w_terminal)
        else:  # the time outside the radius, in units of L (module docstring)
            self.q = StationCost(
                kind=cost,
                n_steps=N,
                target=self.target_n,
                radius=float(radius),
                u_max=self.u_max,
                w_terminal=float(w_terminal),
                length_scale=L,
                w_shape=float(w_shape),
                smooth=float(smooth),
            ).weights
            self.radius_n, self.smooth_n, self.shape_n = float(radius) / L, float(smooth) / L, float(w_shape)
        # altitude-dependent input bounds unless the actuator is the symmetric |u| <= u_max
        self.actuator = (
            None if actuator is None or (isinstance(actuator, Symmetric) and actuator.u_max == self.u_max) else actuator
        )
        self.ru = float(w_u) / N
        self._Hu = 2.0 * self.ru * np.eye(N)
        self.Sz = self.c * np.tri(N + 1, N, -1)  # S_z[i, j] = d z~_i / d u~_j = c [j < i]

    # ------------------------------------------------------------ rollout and cost
    def _dm(self, A: np.ndarray) -> ca.DM:
        """CasADi copy of A, converted once per plan (as costly as a short rollout)."""
        c = self._dm_cache
        if c is None or c[0] is not A:
            c = (A, ca.DM(A))
            self._dm_cache = c
        return c[1]

    def rollout(self, x0n: np.ndarray, u: np.ndarray, A: np.ndarray) -> tuple[np.ndarray, float]:
        """States X (3, N + 1), X[:, 0] = x0n, and the cost J of the normalised inputs u (N,)."""
        X = np.empty((3, self.N + 1))
        X[:, 0] = x0n
        X[:, 1:] = np.asarray(self._roll(x0n, u[None, :], self._dm(A)))
        e = X[:2] - self.target_n[:, None]
        if self.kind == "quadratic":
            return X, float(self.q @ np.sum(e * e, axis=0) + self.ru * (u @ u))
        return X, float(self.q @ twr_terms(e.T, self.radius_n, self.smooth_n, self.shape_n) + self.ru * (u @ u))

    # ------------------------------------------------------------ derivatives
    def stage_derivatives(self, X: np.ndarray, A: np.ndarray, order: int):
        """D (N, 2, 3) = d(dv)/dx~ at the stages X[:, :N] and (order 2) W (N, 2, 3, 3) = d2(dv)/dx~2."""
        N = self.N
        pos = np.empty((N, 3))
        pos[:, 0] = self.L * X[0, :N]
        pos[:, 1] = self.L * X[1, :N]
        pos[:, 2] = self.z_min + self.Hz * X[2, :N]
        ext = np.empty((N, self.r + 1))
        ext[:, 0] = 1.0
        ext[:, 1:] = A.T
        _, J, H = self.wind.derivatives(pos, ext, order)
        g, sc = self.dt / self.L, self._scale
        D = (g * sc) * J
        W = None if H is None else (g * sc[:, None] * sc[None, :]) * H
        return D, W

    def gradient_hessian(self, X: np.ndarray, u: np.ndarray, A: np.ndarray, hess: str):
        """Gradient (N,) and convex Hessian (N, N) of J at (u, X = rollout(u)) (module docstring)."""
        N = self.N
        D, Wc = self.stage_derivatives(X, A, 1 if hess == "gauss-newton" else 2)
        band = sensitivity_band(D)
        Sz = self.Sz
        rhs = (D[:, :, 2:3] * Sz[:N, None, :]).reshape(2 * N, N)
        Sh = _banded_solve(band, rhs, trans=False)
        Sh = np.concatenate([np.zeros((1, 2, N)), Sh.reshape(N, 2, N)], axis=0)  # (N+1, 2, N)
        e = X[:2] - self.target_n[:, None]  # (2, N+1)
        if self.kind == "quadratic":
            ge = 2.0 * (self.q[:, None] * e.T)  # dJ/dx~_h,i  (N+1, 2)
            Q2 = (np.sqrt(self.q)[:, None, None] * Sh).reshape(2 * (N + 1), N)
            H = 2.0 * (Q2.T @ Q2) + self._Hu
        else:
            _, gl, Hl, Hp = twr_terms(e.T, self.radius_n, self.smooth_n, self.shape_n, order=2)
            ge = self.q[:, None] * gl
            M = self.q[:, None, None] * (Hp if hess == "gauss-newton" else Hl)  # (N+1, 2, 2)
            H = Sh.reshape(-1, N).T @ np.einsum("ikl,iln->ikn", M, Sh).reshape(-1, N)
            H = 0.5 * (H + H.T) + self._Hu
        grad = np.einsum("ikn,ik->n", Sh, ge) + 2.0 * self.ru * u
        if hess == "gauss-newton":
            return grad, H
        lam = _banded_solve(band, ge[1:].reshape(2 * N, 1), trans=True).reshape(N, 2)  # lambda_1..N
        if hess == "exact":
            S = np.empty((N - 1, 3, N))
            S[:, :2] = Sh[1:N]
            S[:, 2] = Sz[1:N]
            M = np.einsum("nc,ncpq->npq", lam[1:], Wc[1:])  # lambda_{i+1} . d2 dv_i / dx~2, i >= 1
            H = H + S.reshape(-1, N).T @ (M @ S).reshape(-1, N)
        else:  # "vertical": only d2v/dz2 (the layer structure)
            m = np.einsum("nc,nc->n", lam[1:], Wc[1:, :, 2, 2])
            H = H + Sz[1:N].T @ (m[:, None] * Sz[1:N])
        return grad, convexify(0.5 * (H + H.T))

    # ------------------------------------------------------------ constraints and starts
    def input_bounds(self, z) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) of u~ at normalised altitudes z: the actuator's bounds / u_max (symmetric: -1, 1)."""
        z = np.asarray(z, float)
        if self.actuator is None:
            return np.full(z.shape, -1.0), np.full(z.shape, 1.0)
        lo, hi = self.actuator.bounds(self.z_min + self.Hz * z)
        return np.asarray(lo, float) / self.u_max, np.asarray(hi, float) / self.u_max

    def zbounds(self, z0: float) -> tuple[np.ndarray, np.ndarray]:
        """Bounds of z~_1..z~_N, relaxed (only if x0 is outside the band) to stay reachable: by
        the full-rate return (at the actuator's rates when they depend on the altitude)."""
        i = np.arange(1, self.N + 1)
        if self.actuator is None:
            return np.minimum(0.0, z0 + i * self.c), np.maximum(1.0, z0 - i * self.c)
        if 0.0 <= z0 <= 1.0:
            return np.zeros(self.N), np.ones(self.N)
        lb, ub = np.zeros(self.N), np.ones(self.N)
        if z0 < 0.0:
            lb = np.minimum(0.0, self._sweep(z0, level=1.0, clip_band=False)[1])
        else:
            ub = np.maximum(1.0, self._sweep(z0, level=0.0, clip_band=False)[1])
        return lb, ub

    def _sweep(
        self,
        z0: float,
        u: np.ndarray | None = None,
        level: float | None = None,
        clip_band: bool = True,
        pin: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Forward projection: from z = z0, u~_i = clip(request_i, lo(z), hi(z)) with request_i the
        given u~_i or the rate (level - z) / c that reaches ``level`` this step, or, where
        ``pin``_i = -1 / +1, the bound lo(z) / hi(z) itself; then z_{i+1} is clipped into the
        relaxed band (``clip_band``); z advances. Returns (u~, z~_1..z~_N). The prefix already
        within the bounds (to 1e-12) and not pinned is kept as it is (a vectorised check finds it)."""
        N, c = self.N, self.c
        k, z = 0, float(z0)
        out = np.empty(N)
        if u is not None:
            out[:] = u
            zs = z0 + c * np.concatenate([[0.0], np.cumsum(out[:-1])])
            lo, hi = self.input_bounds(zs)
            zn = zs + c * out
            tol = 1e-12  # the sweep's own output passes (its altitudes carry round-off)
            bad = (out < lo - tol) | (out > hi + tol)
            if clip_band:
                lb, ub = self.zbounds(z0)
                bad |= (zn < lb - tol) | (zn > ub + tol)
            if pin is not None:
                bad |= pin != 0
            if not bad.any():
                return out, zn
            k = int(np.argmax(bad))
            z = float(zs[k])
        elif clip_band:
            lb, ub = self.zbounds(z0)
        zout = np.empty(N)
        if k:
            zout[:k] = z0 + c * np.cumsum(out[:k])
        act, zmin, Hz, um = self.actuator, self.z_min, self.Hz, self.u_max
        assert act is not None  # the callers sweep only for a non-symmetric actuator
        for i in range(k, N):
            blo, bhi = act.bounds(zmin + Hz * z)
            lo_i, hi_i = float(blo) / um, float(bhi) / um
            ui = out[i] if level is None else (level - z) / c
            if pin is not None and pin[i]:
                ui = hi_i if pin[i] > 0 else lo_i
            ui = min(max(ui, lo_i), hi_i)
            if clip_band:
                zi = min(max(z + c * ui, lb[i]), ub[i])
                ui = min(max((zi - z) / c, lo_i), hi_i)
            out[i] = ui
            z = z + c * ui
            zout[i] = z
        return out, zout

    def feasible(self, u: np.ndarray, z0: float) -> np.ndarray:
        """Project an input sequence onto the constraints: symmetric, clip the inputs, then the
        altitude sequentially; else the forward sweep ``_sweep``."""
        if self.actuator is not None:
            return self._sweep(z0, np.asarray(u, float))[0]
        lb, ub = self.zbounds(z0)
        out = np.clip(np.asarray(u, float), -1.0, 1.0)
        zc = z0 + self.c * np.cumsum(out)
        if np.all(zc >= lb - 1e-12) and np.all(zc <= ub + 1e-12):  # usual case: nothing to clip
            return out
        out = out.copy()
        z = z0
        for i in range(self.N):
            zn = min(max(z + self.c * out[i], lb[i]), ub[i])
            out[i] = (zn - z) / self.c
            z = zn
        return np.clip(out, -1.0, 1.0)

    def step_project(self, u: np.ndarray, z0: float, pin: np.ndarray | None = None) -> np.ndarray:
        """A trial point of the line search made feasible: symmetric, the input box (the QP
        keeps the altitudes in the band); else the forward sweep with the inputs ``pin`` = -1 / +1
        (those the QP step keeps at a bound, ``qp_pins``) held at that bound at their new altitude."""
        if self.actuator is None:
            return np.clip(u, -1.0, 1.0)
        return self._sweep(z0, np.asarray(u, float), pin=pin)[0]

    def qp_pins(self, du: np.ndarray, lbx: np.ndarray, ubx: np.ndarray, tol: float = 1e-7) -> np.ndarray | None:
        """-1 / +1 where the iterate sits at its lower / upper input bound and the QP step keeps it
        there, else 0 (None for the symmetric actuator). The bound moves with the altitude, which
        the frozen box does not see; holding such an input at its bound (max climb stays max
        climb) is the first-order consistent reading of the step."""
        if self.actuator is None:
            return None
        pin = np.zeros(du.size, dtype=np.int8)
        pin[(ubx <= tol) & (du >= ubx - tol)] = 1
        pin[(lbx >= -tol) & (du <= lbx + tol)] = -1
        return pin

    def qp_bounds(self, u: np.ndarray, z0: float):
        """(lbx, ubx, lba, uba) of the QP in the step du at the iterate u: the input box, at
        the iterate's altitudes z_0..z_{N-1} (frozen), and the band on c cumsum(du). Relaxed so
        that du = 0 stays feasible (it is, up to round-off, as u is projected)."""
        lb, ub = self.zbounds(z0)
        zc = z0 + self.c * np.cumsum(u)
        if self.actuator is None:
            return -1.0 - u, 1.0 - u, lb - zc, ub - zc
        lo, hi = self.input_bounds(np.concatenate([[z0], zc[:-1]]))
        return (np.minimum(lo - u, 0.0), np.maximum(hi - u, 0.0), np.minimum(lb - zc, 0.0), np.maximum(ub - zc, 0.0))

    def profile(self, name: str, z0: float, n_level_starts: int = 0) -> np.ndarray:
        """Cold start ``name``: hold; climb / descend at full rate (to the band's edge, then hold);
        ``levelk``: full rate to the altitude k / (n_level_starts + 1) of the band, then hold. Full rate
        is the actuator's at each altitude."""
        if name == "hold":
            return self.feasible(np.zeros(self.N), z0)
        zl = {"climb": 1.0, "descend": 0.0}.get(name)
        if zl is None:
            zl = int(name[5:]) / (n_level_starts + 1)
        if self.actuator is not None:
            return self._sweep(z0, level=zl)[0]
        # closed form of the sequentially clipped full-rate profile (from outside the band it
        # returns into it at full rate, which the relaxed bounds allow)
        steps = np.clip(abs(zl - z0) / self.c - np.arange(self.N), 0.0, 1.0)
        return self.feasible(np.sign(zl - z0) * steps, z0)
