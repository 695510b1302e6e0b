"""A Gaussian process of the forecast's error, continuous in (x, y, pressure, time).

What a balloon measures is the wind it drifts with; minus the forecast there, that is a sample
of the forecast's error e = (u, v)_true - (u, v)_forecast at (x_j, y_j, p_j, t_j). The error is
modelled as two independent zero-mean GPs (u and v) with one separable squared-exponential
kernel

    k = s^2 exp(-((x - x')^2 + (y - y')^2) / (2 l^2) - (p - p')^2 / (2 l_p^2) - (t - t')^2 / (2 tau^2)),

l = ``length_scale_km``, l_p = ``length_scale_pa``, tau = ``time_scale_h``, s = ``signal_std_mps``,
plus ``noise_std_mps`` on every sample. The posterior mean m(x, y, p, t) = k(., X) alpha,
alpha = (K + noise^2 I)^-1 E, corrects the forecast anywhere, also ahead in time (it relaxes to
the forecast, m -> 0, over a few tau). The samples of the last ``window_h`` hours are kept, at
most ``max_points`` (the newest). Unlike ``romexp.estimators.gp`` (the same GP projected on a
flow model's modes) nothing is lost outside a basis: this is the peer baseline of balloon
navigation (BLE's own ``WindGP`` is this model with its own kernel).

Cost. Because the kernel is separable and grids are tensor grids, the mean on a grid of S times
x K pressures x ny x nx is one product (S K 2, n) x (n, ny nx) of the per-axis kernel factors;
``mean_grid`` evaluates it on a coarse horizontal grid and the caller interpolates (the error's
horizontal scales are hundreds of km). Plain NumPy/SciPy (Cholesky); the tests check it
against scikit-learn's GaussianProcessRegressor.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from romexp.conventions import HOUR, KM


class ErrorGP:
    """GP of the forecast error from point samples (module docstring)."""

    def __init__(
        self,
        length_scale_km: float = 300.0,
        length_scale_pa: float = 400.0,
        time_scale_h: float = 6.0,
        signal_std_mps: float = 1.0,
        noise_std_mps: float = 0.1,
        window_h: float = 12.0,
        max_points: int = 160,
    ):
        for key, v in (
            ("length_scale_km", length_scale_km),
            ("length_scale_pa", length_scale_pa),
            ("time_scale_h", time_scale_h),
            ("signal_std_mps", signal_std_mps),
            ("noise_std_mps", noise_std_mps),
            ("window_h", window_h),
            ("max_points", max_points),
        ):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) or v <= 0:
                raise ValueError(f"correction.{key}={v!r}: must be a positive number")
        self.l = float(length_scale_km) * KM
        self.lp = float(length_scale_pa)
        self.tau = float(time_scale_h) * HOUR
        self.s2 = float(signal_std_mps) ** 2
        self.noise2 = float(noise_std_mps) ** 2
        self.window = float(window_h) * HOUR
        self.max_points = int(max_points)
        self.reset()

    def reset(self) -> ErrorGP:
        self.X_ = np.zeros((0, 4))  # (n, 4) x (m), y (m), p (Pa), t (s)
        self.E_ = np.zeros((0, 2))  # (n, 2) error u, v (m/s)
        self.alpha_ = np.zeros((0, 2))
        return self

    @property
    def n_points(self) -> int:
        return self.X_.shape[0]

    def add(self, x: float, y: float, p: float, t: float, eu: float, ev: float) -> None:
        """One error sample (m, m, Pa, s; m/s). Drops samples older than the window; refits."""
        if not np.all(np.isfinite([x, y, p, t, eu, ev])):
            return
        self.X_ = np.vstack([self.X_, [x, y, p, t]])
        self.E_ = np.vstack([self.E_, [eu, ev]])
        keep = np.flatnonzero(self.X_[:, 3] >= t - self.window)[-self.max_points :]
        self.X_, self.E_ = self.X_[keep], self.E_[keep]
        self._fit()

    def _factors(self, X: np.ndarray, x, y, p, t):
        """Per-axis kernel factors between query coordinates and the samples: (len(q), n) each."""
        fx = np.exp(-((np.asarray(x, float)[:, None] - X[None, :, 0]) ** 2) / (2 * self.l**2))
        fy = np.exp(-((np.asarray(y, float)[:, None] - X[None, :, 1]) ** 2) / (2 * self.l**2))
        fp = np.exp(-((np.asarray(p, float)[:, None] - X[None, :, 2]) ** 2) / (2 * self.lp**2))
        ft = np.exp(-((np.asarray(t, float)[:, None] - X[None, :, 3]) ** 2) / (2 * self.tau**2))
        return fx, fy, fp, ft

    def kernel(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        d = (A[:, None, :] - B[None, :, :]) / np.array([self.l, self.l, self.lp, self.tau])
        return self.s2 * np.exp(-0.5 * np.sum(d**2, axis=-1))

    def _fit(self) -> None:
        X = self.X_
        K = self.kernel(X, X)
        K[np.diag_indices_from(K)] += self.noise2
        c = scipy.linalg.cho_factor(K, lower=True, check_finite=False)
        self.alpha_ = scipy.linalg.cho_solve(c, self.E_, check_finite=False)

    def mean_points(self, x, y, p, t) -> np.ndarray:
        """(n_q, 2) posterior mean error at points (arrays broadcast together)."""
        x, y, p, t = (np.atleast_1d(a).astype(float) for a in np.broadcast_arrays(x, y, p, t))
        if self.n_points == 0:
            return np.zeros((x.size, 2))
        fx, fy, fp, ft = self._factors(self.X_, x.ravel(), y.ravel(), p.ravel(), t.ravel())
        return self.s2 * (fx * fy * fp * ft) @ self.alpha_

    def mean_grid(self, t, p, y, x) -> np.ndarray:
        """(S, K, ny, nx, 2) posterior mean error on the tensor grid of the given axes."""
        t, p, y, x = (np.atleast_1d(np.asarray(a, float)) for a in (t, p, y, x))
        out_shape = (t.size, p.size, y.size, x.size, 2)
        if self.n_points == 0:
            return np.zeros(out_shape)
        fx, fy, fp, ft = self._factors(self.X_, x, y, p, t)
        A = self.s2 * ft[:, None, None, :] * fp[None, :, None, :] * self.alpha_.T[None, None, :, :]  # (S, K, 2, n)
        B = (fy[:, None, :] * fx[None, :, :]).reshape(-1, self.n_points)  # (ny nx, n)
        m = A.reshape(-1, self.n_points) @ B.T  # one BLAS product: (S K 2, ny nx)
        return np.moveaxis(m.reshape(t.size, p.size, 2, y.size, x.size), 2, -1)
