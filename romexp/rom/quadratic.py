"""Quadratic reduced-order dynamics and their RK4 discretization.

    da/dt = b + L a + Q(a, a),    Q(a, a)_k = sum_ij Q[k, i, j] a_i a_j
with b (r,) in m s-2, L (r, r) in 1/s, Q (r, r, r) in 1/m. Every flow model of romexp
(Galerkin, calibrated Galerkin, operator inference, DMD, persistence) produces these three
operators; this module integrates them.

The discrete map f_d is classical RK4 over ``dt`` split into ``ceil(dt / max_substep_s)``
equal substeps; its Jacobian is the exact derivative of that integrator (the chain rule
through the RK4 stages with the analytic right-hand-side Jacobian), not a finite difference.

A state whose norm exceeds ``bound`` (set at fit time from the training coefficients) or is
not finite is scaled back onto the bound (or reset to 0) and counted in ``n_blowups_``:
an unstable model then gives bounded forecasts and no NaN reaches the estimator or planner.

Speed. ``forecast`` (the closed loop asks for an N-step forecast at every sampling instant)
runs compiled (``romexp._native``: ~0.02 ms for 72 steps at r = 10) when a C compiler is
available, else as a CasADi SX function built once per model, dt and n: the RK4 map with the symmetric quadratic term on its r (r + 1) / 2 distinct
products, ``mapaccum`` over the n steps; ~0.9 ms for 72 steps at r = 10 against ~2.5 ms for
the NumPy loop, whose Python overhead dominates at this size. The forecast is checked
afterwards: if any state is non-finite or beyond ``bound`` (the guard would have acted), it
is recomputed by the NumPy loop, so guard semantics and ``n_blowups_`` are unchanged.
Subclasses that override ``rhs``, ``_rk4``, ``step`` or ``_guard`` always take the NumPy loop.
The two paths agree to round-off (tests). (``step_with_jacobian`` stays NumPy: as an SX
function with its Jacobian it was slower, 0.19 against 0.08 ms.)
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np


def quadratic_rhs(b: np.ndarray, L: np.ndarray, Q: np.ndarray, a: np.ndarray) -> np.ndarray:
    return b + L @ a + np.einsum("kij,i,j->k", Q, a, a)


def quadratic_jacobian(L: np.ndarray, Q: np.ndarray, a: np.ndarray) -> np.ndarray:
    return L + np.einsum("kmj,j->km", Q, a) + np.einsum("kim,i->km", Q, a)


class QuadraticROM:
    """Base of the flow models: holds fitted ``b_``, ``L_``, ``Q_``, ``basis_``; integrates them.

    Subclasses implement ``fit(train)`` and set the fitted attributes, then call
    ``_set_bound(train_coeffs)``.
    """

    max_substep_s: float = 600.0
    bound_factor: float = 3.0

    b_: np.ndarray
    L_: np.ndarray
    Q_: np.ndarray

    def _set_bound(self, coeffs: np.ndarray) -> None:
        norms = np.linalg.norm(np.atleast_2d(coeffs), axis=1)
        self.bound_ = float(self.bound_factor * max(norms.max(), 1e-12))
        self.n_blowups_ = 0
        self._Qsym = 0.5 * (self.Q_ + np.transpose(self.Q_, (0, 2, 1)))

    def _fit_statistics(self, train) -> None:
        """``coeff_cov_`` (P0) and ``residual_cov(dt)`` (Q) on the training spans, for the
        Kalman filters (``romexp.rom.statistics``); left unset when no segment has a step pair."""
        from romexp.rom.statistics import fit_statistics

        self.statistics_ = fit_statistics(self, train)
        if self.statistics_ is not None:
            self.coeff_cov_ = self.statistics_.cov
            self.residual_cov = self.statistics_.residual_cov

    @property
    def n_modes(self) -> int:
        return int(self.b_.shape[0])

    def rhs(self, a: np.ndarray) -> np.ndarray:
        return self.b_ + self.L_ @ a + np.einsum("kij,i,j->k", self._Qsym, a, a)

    def rhs_jacobian(self, a: np.ndarray) -> np.ndarray:
        return self.L_ + 2.0 * np.einsum("kmj,j->km", self._Qsym, a)

    def _guard(self, a: np.ndarray) -> np.ndarray:
        if not np.all(np.isfinite(a)):
            self.n_blowups_ += 1
            return np.zeros_like(a)
        n = float(np.linalg.norm(a))
        if n > self.bound_:
            self.n_blowups_ += 1
            return a * (self.bound_ / n)
        return a

    def _substeps(self, dt: float) -> tuple[int, float]:
        n = max(1, math.ceil(abs(dt) / self.max_substep_s - 1e-9))
        return n, dt / n

    def _rk4(self, a: np.ndarray, h: float) -> np.ndarray:
        k1 = self.rhs(a)
        k2 = self.rhs(a + 0.5 * h * k1)
        k3 = self.rhs(a + 0.5 * h * k2)
        k4 = self.rhs(a + h * k3)
        return a + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)

    def _rk4_jac(self, a: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
        eye = np.eye(a.size)
        k1, J1 = self.rhs(a), self.rhs_jacobian(a)
        a2 = a + 0.5 * h * k1
        k2 = self.rhs(a2)
        J2 = self.rhs_jacobian(a2) @ (eye + 0.5 * h * J1)
        a3 = a + 0.5 * h * k2
        k3 = self.rhs(a3)
        J3 = self.rhs_jacobian(a3) @ (eye + 0.5 * h * J2)
        a4 = a + h * k3
        k4 = self.rhs(a4)
        J4 = self.rhs_jacobian(a4) @ (eye + h * J3)
        a_next = a + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        return a_next, eye + (h / 6.0) * (J1 + 2 * J2 + 2 * J3 + J4)

    def step(self, a: np.ndarray, dt: float) -> np.ndarray:
        n, h = self._substeps(dt)
        a = np.asarray(a, dtype=float)
        for _ in range(n):
            a = self._rk4(a, h)
        return self._guard(a)

    def step_jacobian(self, a: np.ndarray, dt: float) -> np.ndarray:
        n, h = self._substeps(dt)
        a = np.asarray(a, dtype=float)
        J = np.eye(a.size)
        for _ in range(n):
            a, Js = self._rk4_jac(a, h)
            J = Js @ J
        return J

    def step_with_jacobian(self, a: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """f_d(a) and its Jacobian in one pass (what the EKF needs).

        When the guard acts, the Jacobian is that of the guarded map, so it stays finite too:
        (bound / |a|) (I - a a^T / |a|^2) J for a state scaled back onto the bound, 0 for a
        non-finite state reset to 0 (and 0 for any Jacobian that overflowed)."""
        n, h = self._substeps(dt)
        a = np.asarray(a, dtype=float)
        J = np.eye(a.size)
        with np.errstate(over="ignore", invalid="ignore"):
            for _ in range(n):
                a, Js = self._rk4_jac(a, h)
                J = Js @ J
            before = self.n_blowups_
            out = self._guard(a)
            if self.n_blowups_ != before and np.all(np.isfinite(a)):  # scaled back onto the bound
                e = a / np.linalg.norm(a)
                J = (self.bound_ / np.linalg.norm(a)) * (J - np.outer(e, e @ J))
            elif self.n_blowups_ != before:                               # reset to 0: a constant map
                J = np.zeros_like(J)
        if not np.all(np.isfinite(J)):
            J = np.zeros_like(J)
        return out, J

    def forecast(self, a0: np.ndarray, dt: float, n: int) -> np.ndarray:
        if n >= 1 and self._compiled_ok():
            a0 = np.asarray(a0, dtype=float).reshape(-1)
            if np.all(np.isfinite(a0)) and float(np.linalg.norm(a0)) <= self.bound_:
                traj = self._forecast_native(a0, dt, n)
                if traj is None:
                    traj = np.asarray(self._forecast_fn(dt, n)(a0)).T  # (n, r): a_1..a_n
                if np.all(np.isfinite(traj)) and float(np.max(np.linalg.norm(traj, axis=1))) <= self.bound_:
                    out = np.empty((n + 1, a0.size))
                    out[0] = a0
                    out[1:] = traj
                    return out
        return self._forecast_loop(a0, dt, n)

    def _forecast_loop(self, a0: np.ndarray, dt: float, n: int) -> np.ndarray:
        """The reference forecast: n calls of ``step`` (guard after each)."""
        out = np.empty((n + 1, np.size(a0)))
        out[0] = a0
        for i in range(n):
            out[i + 1] = self.step(out[i], dt)
        return out

    # ------------------------------------------------------------ compiled path
    def _compiled_ok(self) -> bool:
        cls = type(self)
        return (cls.rhs is QuadraticROM.rhs and cls._rk4 is QuadraticROM._rk4 and cls.step is QuadraticROM.step
                and cls._guard is QuadraticROM._guard and hasattr(self, "_Qsym") and hasattr(self, "bound_"))

    def _casadi_cache(self) -> dict:
        """Per-model cache of CasADi functions, invalidated when the operators are replaced."""
        key = (self.b_, self.L_, self._Qsym, float(self.max_substep_s))
        c = self.__dict__.get("_ca_cache")
        if c is None or any(x is not y for x, y in zip(c["key"][:3], key[:3])) or c["key"][3] != key[3]:
            c = {"key": key, "step": {}, "forecast": {}}
            self.__dict__["_ca_cache"] = c
        return c

    def _casadi_step(self, dt: float) -> ca.Function:
        """a -> f_d(a) as a CasADi SX function (built once per dt)."""
        cache = self._casadi_cache()
        dt = float(dt)
        if dt not in cache["step"]:
            r = self.n_modes
            a = ca.SX.sym("a", r)
            iu, ju = np.triu_indices(r)
            Qs = self._Qsym
            Qu = np.where((iu == ju)[None, :], Qs[:, iu, ju], 2.0 * Qs[:, iu, ju])  # distinct products
            b, L, Qu_dm = ca.DM(self.b_), ca.DM(self.L_), ca.DM(Qu)

            def rhs(v):
                p = ca.vertcat(*[v[int(i)] * v[int(j)] for i, j in zip(iu, ju)])
                return b + ca.mtimes(L, v) + ca.mtimes(Qu_dm, p)

            n_sub, h = self._substeps(dt)
            x = a
            for _ in range(n_sub):
                k1 = rhs(x)
                k2 = rhs(x + 0.5 * h * k1)
                k3 = rhs(x + 0.5 * h * k2)
                k4 = rhs(x + h * k3)
                x = x + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
            cache["step"][dt] = ca.Function("rom_step", [a], [x])
        return cache["step"][dt]

    def _forecast_native(self, a0: np.ndarray, dt: float, n: int) -> np.ndarray | None:
        """a_1..a_n (n, r) by the compiled RK4 (``romexp._native``), or None when unavailable."""
        from romexp import _native

        so = _native.lib()
        if so is None:
            return None
        cache = self._casadi_cache()
        ops = cache.get("native")
        if ops is None:
            r = self.n_modes
            ops = cache["native"] = (np.ascontiguousarray(self.b_, dtype=float),
                                     np.ascontiguousarray(self.L_, dtype=float),
                                     np.ascontiguousarray(self._Qsym, dtype=float).reshape(r, r * r),
                                     _native.forecast_workspace(r))
        b, L, Qs, work = ops
        n_sub, h = self._substeps(dt)
        out = np.empty((n, a0.size))
        a0 = np.ascontiguousarray(a0, dtype=float)
        so.quad_forecast(a0.size, int(n), int(n_sub), float(h), *(_native.ptr(v) for v in (b, L, Qs, a0, out, work)))
        return out

    def _forecast_fn(self, dt: float, n: int) -> ca.Function:
        cache = self._casadi_cache()
        key = (float(dt), int(n))
        if key not in cache["forecast"]:
            cache["forecast"][key] = self._casadi_step(dt).mapaccum("rom_forecast", int(n))
        return cache["forecast"][key]
