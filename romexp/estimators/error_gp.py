"""A Gaussian process of the forecast's error, continuous in (x, y, pressure, time).

What a balloon measures is the wind it drifts with; minus the forecast there, that is a sample
of the forecast's error e = (u, v)_true - (u, v)_forecast at (x_j, y_j, p_j, t_j). The error is
modelled as two independent zero-mean GPs (u and v) with one stationary kernel of the scaled
distance r^2 = ((x - x')^2 + (y - y')^2) / l^2 + (p - p')^2 / l_p^2 + (t - t')^2 / tau^2,

    kernel="squared_exponential":  k = s^2 exp(-r^2 / 2)   (separable: a product over axes)
    kernel="exponential":          k = s^2 exp(-r)         (Matern nu = 1/2, BLE's ``WindGP``)

l = ``length_scale_km``, l_p = ``length_scale_pa``, tau = ``time_scale_h``, s = ``signal_std_mps``,
plus ``noise_std_mps`` on every sample. The exponential kernel's rough, short-tailed correlation
does not extrapolate a cluster of samples the way the smooth one does, so ahead in time and away
from the track it stays between the measurements and the forecast
(``benchmarks/gp_skill.py`` measures both against the truth). The posterior mean m(x, y, p, t) = k(., X) alpha,
alpha = (K + noise^2 I)^-1 E, corrects the forecast anywhere, also ahead in time (it relaxes to
the forecast, m -> 0, over a few tau). The samples of the last ``window_h`` hours are kept, at
most ``max_points`` (the newest). Unlike ``romexp.estimators.gp`` (the same GP projected on a
flow model's modes) nothing is lost outside a basis: this is the peer baseline of balloon
navigation (BLE's own ``WindGP`` is this model with its own kernel).

Cost. The squared-exponential kernel is separable and grids are tensor grids, so its mean on a
grid of S times x K pressures x ny x nx is one product (S K 2, n) x (n, ny nx) of the per-axis
kernel factors; the exponential kernel is not separable, and its grid mean is a compiled loop
over (grid nodes x samples) (``_exp_grid_mean``: NumPy would need that many temporaries). Callers
evaluate on a coarse grid and interpolate (the error's scales are hundreds of km and hours).
Fits are NumPy/SciPy (Cholesky); the tests check both kernels against scikit-learn's
GaussianProcessRegressor.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from romexp.conventions import HOUR, KM
from romexp.kernels._jit import njit

KERNELS = ("squared_exponential", "exponential")


@njit
def _exp_grid_mean(t, p, y, x, X, alpha, scale, s2):
    """(S, K, ny, nx, 2) sum_i s2 exp(-|(q - X_i) / scale|) alpha_i on the tensor grid of the axes."""
    n = X.shape[0]
    out = np.zeros((t.size, p.size, y.size, x.size, 2))
    dx2 = np.empty((x.size, n))
    dy2 = np.empty((y.size, n))
    for i in range(x.size):
        for m in range(n):
            dx2[i, m] = ((x[i] - X[m, 0]) / scale[0]) ** 2
    for j in range(y.size):
        for m in range(n):
            dy2[j, m] = ((y[j] - X[m, 1]) / scale[1]) ** 2
    for a in range(t.size):
        for k in range(p.size):
            tp = np.empty(n)
            for m in range(n):
                tp[m] = ((t[a] - X[m, 3]) / scale[3]) ** 2 + ((p[k] - X[m, 2]) / scale[2]) ** 2
            for j in range(y.size):
                for i in range(x.size):
                    su, sv = 0.0, 0.0
                    for m in range(n):
                        w = np.exp(-np.sqrt(tp[m] + dy2[j, m] + dx2[i, m]))
                        su += w * alpha[m, 0]
                        sv += w * alpha[m, 1]
                    out[a, k, j, i, 0] = s2 * su
                    out[a, k, j, i, 1] = s2 * sv
    return out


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
        kernel: str = "squared_exponential",
    ):
        if kernel not in KERNELS:
            raise ValueError(f"correction.kernel={kernel!r}: must be one of {', '.join(KERNELS)}")
        self.kernel_name = kernel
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

    @property
    def scale_(self) -> np.ndarray:
        return np.array([self.l, self.l, self.lp, self.tau])

    def kernel(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        r2 = np.sum(((A[:, None, :] - B[None, :, :]) / self.scale_) ** 2, axis=-1)
        return self.s2 * (np.exp(-0.5 * r2) if self.kernel_name == "squared_exponential" else np.exp(-np.sqrt(r2)))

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
        if self.kernel_name == "exponential":
            return self.kernel(np.column_stack([a.ravel() for a in (x, y, p, t)]), self.X_) @ self.alpha_
        fx, fy, fp, ft = self._factors(self.X_, x.ravel(), y.ravel(), p.ravel(), t.ravel())
        return self.s2 * (fx * fy * fp * ft) @ self.alpha_

    def mean_grid(self, t, p, y, x) -> np.ndarray:
        """(S, K, ny, nx, 2) posterior mean error on the tensor grid of the given axes."""
        t, p, y, x = (np.atleast_1d(np.asarray(a, float)) for a in (t, p, y, x))
        out_shape = (t.size, p.size, y.size, x.size, 2)
        if self.n_points == 0:
            return np.zeros(out_shape)
        if self.kernel_name == "exponential":
            return _exp_grid_mean(t, p, y, x, self.X_, np.ascontiguousarray(self.alpha_), self.scale_, self.s2)
        fx, fy, fp, ft = self._factors(self.X_, x, y, p, t)
        A = self.s2 * ft[:, None, None, :] * fp[None, :, None, :] * self.alpha_.T[None, None, :, :]  # (S, K, 2, n)
        B = (fy[:, None, :] * fx[None, :, :]).reshape(-1, self.n_points)  # (ny nx, n)
        m = A.reshape(-1, self.n_points) @ B.T  # one BLAS product: (S K 2, ny nx)
        return np.moveaxis(m.reshape(t.size, p.size, 2, y.size, x.size), 2, -1)
