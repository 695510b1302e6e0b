"""Damped persistence: an AR(1) / Ornstein–Uhlenbeck relaxation per POD mode.

    da_i/dt = -(a_i - m_i) / tau_i          (b_i = m_i / tau_i, L = diag(-1 / tau_i), Q = 0)

so the flow model is a ``QuadraticROM`` and reuses its RK4 map, Jacobian and forecast. The
exact discrete map over the sampling step dt is a_{k+1} = m + phi (a_k - m) with
phi = exp(-dt / tau); per mode, (phi_i, c_i) of a_{k+1} = phi_i a_k + c_i are fitted by least
squares on the consecutive training coefficients INSIDE each segment (never across a gap or a
forecast reset, see ``romexp.data.contract.error_dataset``), then tau_i = -dt / ln phi_i and
m_i = c_i / (1 - phi_i). It is the natural model of a forecast ERROR that decorrelates.

Damping only: phi_i is clipped to [exp(-dt / tau_min), exp(-dt / tau_max)] (a fitted
phi >= 1, an error that does not decay on the training spans, gives tau_max: persistence
about m; ``tau_max_h = inf`` then means plain persistence, b = L = 0 for that mode).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import xarray as xr

from romexp.conventions import HOUR
from romexp.rom.dmd import sampling_step, snapshot_pairs
from romexp.rom.opinf import check_integration, check_truncation, projected_training_data
from romexp.rom.quadratic import QuadraticROM
from romexp.rom.stationary import stationary_training_data

MODES = ("pod", "stationary")


def fit_ar1(
    a: np.ndarray,
    dt: float,
    segs: Sequence[slice] | None = None,
    tau_min_s: float = 0.0,
    tau_max_s: float = math.inf,
    zero_mean: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """(tau (r,) s, m (r,) m/s) of the per-mode AR(1) fit (module docstring) to ``a`` (n, r);
    ``zero_mean``: c = 0 (m = 0), phi = sum x y / sum x^2 (coefficients of an anomaly)."""
    X, Y = snapshot_pairs(a, segs)
    if X.shape[0] < 2:
        raise ValueError(f"AR(1) fit needs at least 2 snapshot pairs inside segments, got {X.shape[0]}")
    r = X.shape[1]
    phi_lo = math.exp(-dt / tau_min_s) if tau_min_s > 0 else 0.0
    phi_hi = math.exp(-dt / tau_max_s) if math.isfinite(tau_max_s) else 1.0
    tau, m = np.empty(r), np.zeros(r)
    for i in range(r):
        A = np.column_stack([X[:, i], np.ones(X.shape[0])])
        if zero_mean:
            phi = float(X[:, i] @ Y[:, i]) / float(X[:, i] @ X[:, i]) if np.any(X[:, i]) else 1.0
        else:
            (phi, c), *_ = np.linalg.lstsq(A, Y[:, i], rcond=None)
        mean_x = float(X[:, i].mean())
        if not np.isfinite(phi):
            phi, c = 1.0, 0.0
        phi = float(min(max(phi, phi_lo), phi_hi))
        if phi >= 1.0:
            tau[i], m[i] = math.inf, 0.0
            continue
        # refit the intercept for the clipped slope: c = mean(y) - phi mean(x)
        c = 0.0 if zero_mean else float(Y[:, i].mean() - phi * mean_x)
        tau[i] = -dt / math.log(phi) if phi > 0 else 0.0
        m[i] = c / (1.0 - phi)
    return tau, m


class DampedPersistence(QuadraticROM):
    """POD basis of the training snapshots, each coefficient relaxing to its mean (AR(1)).

    n_modes, energy: truncation. modes: 'pod' (POD of the training snapshots) or 'stationary'
    (Karhunen-Loeve modes of their horizontally stationary covariance, ``romexp.rom.stationary``:
    for a forecast error seen in few independent episodes; the coefficients are then anomalies
    about the shrunk mean and relax to 0, m = 0). tau_min_h, tau_max_h: bounds on the fitted relaxation
    times (h); tau_min_h also keeps the RK4 substeps stable (needs max_substep_s / tau <= 2.7).
    After ``fit``: ``basis_``, ``b_``, ``L_``, ``Q_`` (= 0), ``tau_`` (s, inf = persistence),
    ``m_`` (m/s), ``train_coeffs_``, ``error_covariance_`` (stationary modes: the
    ``StationaryCovariance``, else None).
    """

    def __init__(
        self,
        n_modes: int | None = 10,
        energy: float | None = None,
        tau_min_h: float = 0.5,
        tau_max_h: float = math.inf,
        max_substep_s: float = 600.0,
        bound_factor: float = 3.0,
        modes: str = "pod",
    ):
        check_truncation(n_modes, energy)
        if modes not in MODES:
            raise ValueError(f"flow_model.modes={modes!r}: one of {', '.join(MODES)}")
        self.modes = modes
        self.n_modes_requested, self.energy = n_modes, energy
        self.max_substep_s, self.bound_factor = check_integration(max_substep_s, bound_factor)
        for name, v in (("tau_min_h", tau_min_h), ("tau_max_h", tau_max_h)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0:
                raise ValueError(f"flow_model.{name}={v!r}: must be a number > 0 (h; tau_max_h may be .inf)")
        if not tau_max_h > tau_min_h:
            raise ValueError(f"flow_model.tau_max_h={tau_max_h!r}: must be > tau_min_h={tau_min_h!r}")
        if tau_min_h * HOUR < self.max_substep_s / 2.5:
            raise ValueError(
                f"flow_model.tau_min_h={tau_min_h!r}: must be >= max_substep_s / 2.5 = "
                f"{self.max_substep_s / 2.5 / HOUR:.3g} h (RK4 stability)"
            )
        self.tau_min_h, self.tau_max_h = float(tau_min_h), float(tau_max_h)

    def fit(self, train: xr.Dataset) -> DampedPersistence:
        if self.modes == "stationary":
            self.basis_, coeffs, t, segs, self.error_covariance_ = stationary_training_data(
                train, self.n_modes_requested, self.energy
            )
        else:
            self.basis_, coeffs, t, segs = projected_training_data(train, self.n_modes_requested, self.energy)
            self.error_covariance_ = None
        dt = sampling_step(t, segs)
        self.tau_, self.m_ = fit_ar1(
            coeffs, dt, segs, self.tau_min_h * HOUR, self.tau_max_h * HOUR, zero_mean=self.modes == "stationary"
        )
        rate = np.where(np.isfinite(self.tau_), 1.0 / np.where(np.isfinite(self.tau_), self.tau_, 1.0), 0.0)
        r = self.basis_.n_modes
        self.b_ = rate * self.m_
        self.L_ = np.diag(-rate)
        self.Q_ = np.zeros((r, r, r))
        self.train_coeffs_ = coeffs
        self._set_bound(coeffs)
        return self
