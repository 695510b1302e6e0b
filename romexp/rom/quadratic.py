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

Numerics. ``step``, ``step_jacobian``, ``step_with_jacobian`` and ``forecast`` run the
compiled kernels of ``romexp.kernels.rk4`` (numba; the NumPy reference they are tested
against lives in tests/kernels/reference.py).
They integrate the fitted operators ``b_``, ``L_``, ``Q_``; ``rhs`` and ``rhs_jacobian`` are
NumPy evaluations of the same f for callers that need f itself (overriding them does not
change the integrator).
"""

from __future__ import annotations

import math

import numpy as np

from romexp.kernels import rk4


def quadratic_rhs(b: np.ndarray, L: np.ndarray, Q: np.ndarray, a: np.ndarray) -> np.ndarray:
    return b + L @ a + np.einsum("kij,i,j->k", Q, a, a)


def quadratic_jacobian(L: np.ndarray, Q: np.ndarray, a: np.ndarray) -> np.ndarray:
    return L + np.einsum("kmj,j->km", Q, a) + np.einsum("kim,i->km", Q, a)


def _vec(a) -> np.ndarray:
    """A C-contiguous float64 vector (one numba specialisation per kernel, no recompiles)."""
    return np.ascontiguousarray(np.asarray(a, dtype=np.float64).reshape(-1))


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

    def _substeps(self, dt: float) -> tuple[int, float]:
        n = max(1, math.ceil(abs(dt) / self.max_substep_s - 1e-9))
        return n, dt / n

    def _ops(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(b, M, L, Qs flattened) as the kernels take them, cached until an operator is replaced."""
        key = (self.b_, self.L_, self._Qsym)
        c = self.__dict__.get("_kernel_ops")
        if c is None or any(x is not y for x, y in zip(c[0], key)):
            r = self.n_modes
            b, L = (np.ascontiguousarray(x, dtype=np.float64) for x in (self.b_, self.L_))
            Qs = np.ascontiguousarray(self._Qsym, dtype=np.float64)
            M = rk4.fused_operator(L, Qs)
            Qf = Qs.reshape(r, r * r) if M.shape[1] > r else np.zeros((r, 0))  # linear: no quadratic term
            c = (key, (b, M, L, Qf))
            self.__dict__["_kernel_ops"] = c
        return c[1]

    def step(self, a: np.ndarray, dt: float) -> np.ndarray:
        return self.forecast(a, dt, 1)[1]

    def step_jacobian(self, a: np.ndarray, dt: float) -> np.ndarray:
        n, h = self._substeps(dt)
        b, M, L, Qs = self._ops()
        return rk4.quad_step_jacobian(b, M, L, Qs, _vec(a), n, h)[1]

    def step_with_jacobian(self, a: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """f_d(a) and its Jacobian in one pass (what the EKF needs).

        When the guard acts, the Jacobian is that of the guarded map, so it stays finite too:
        (bound / |a|) (I - a a^T / |a|^2) J for a state scaled back onto the bound, 0 for a
        non-finite state reset to 0 (and 0 for any Jacobian that overflowed)."""
        n, h = self._substeps(dt)
        b, M, L, Qs = self._ops()
        a_raw, J = rk4.quad_step_jacobian(b, M, L, Qs, _vec(a), n, h)
        out = a_raw.copy()
        acted = rk4.guard(out, self.bound_)
        if acted:
            self.n_blowups_ += 1
        with np.errstate(over="ignore", invalid="ignore"):
            if acted == 1:  # scaled back onto the bound
                e = a_raw / np.linalg.norm(a_raw)
                J = (self.bound_ / np.linalg.norm(a_raw)) * (J - np.outer(e, e @ J))
            elif acted == 2:  # reset to 0: a constant map
                J = np.zeros_like(J)
        if not np.all(np.isfinite(J)):
            J = np.zeros_like(J)
        return out, J

    def forecast(self, a0: np.ndarray, dt: float, n: int) -> np.ndarray:
        """(n + 1, r): a0 and n guarded steps (``romexp.kernels.rk4.quad_forecast``)."""
        n_sub, h = self._substeps(dt)
        b, M, _, _ = self._ops()
        out, blowups = rk4.quad_forecast(b, M, _vec(a0), int(n), n_sub, h, self.bound_)
        self.n_blowups_ += blowups
        return out
