"""Gaussian-process correction of the wind from the measured points (the peer baseline).

What balloon-navigation simulators do: the forecast (or the basis mean) is corrected by a GP
regression of the measured deviations, with no model dynamics.

Data. At step k the observation gives, at p positions x_j (the fixed sensors and the agent),
the measured horizontal wind minus the basis mean there, d_j = (u, v)_j - ubar(x_j) =
``obs.y`` (rows u1, v1, u2, v2, ...): for an anchored model (``basis_`` = the error basis,
mean ebar) it is the measured forecast error minus ebar. The GP keeps the points of the last
``window_h`` hours (t - t_j <= window), at most ``max_points`` of them (the newest).
Prior. u and v deviations are independent zero-mean GPs (so far from all data the field is the
basis mean: a = 0) with the separable squared-exponential kernel in (x, y, z, t)
    k((x, t), (x', t')) = s2 exp(-|x_h - x'_h|^2 / (2 l^2) - (z - z')^2 / (2 l_z^2) - (t - t')^2 / (2 tau^2)),
l = ``length_scale_km``, l_z = ``length_scale_alt_km``, tau = ``time_scale_h``, each null =
from the training error statistics: the squared-exponential scales fitted to the empirical
correlograms of the forecast error of the training episodes (``model.error_scales_`` of an
anchored model, ``romexp.rom.stationary.correlation_scales``; strato, episodes 0-9: about
380 km, 0.34 km, 7 h: the levels, ~700 m apart, are nearly independent); s2 =
``signal_std_mps``^2 or, when null, the model's error statistics: the volume mean over the grid
of Var(u) and Var(v) under the coefficient covariance (``coeff_cov_`` when the model has it,
else diag of the POD energies), averaged over u and v, plus the unresolved variance of the
basis (``noise.representation_std``^2). Noise: obs.noise_std^2 per value, plus a jitter of
1e-8 s2 (raised tenfold if the Cholesky factorisation fails) so noise-free data are factorable.
Posterior mean at time t, per component c:
    m_c(g, t) = sum_j k((g, t), (x_j, t_j)) alpha_cj,   alpha_c = (K + diag(sigma_j^2))^-1 d_c.
Output (the Estimator protocol): the projection of the posterior mean field on the modes,
    a_hat_i = <m, phi_i> = sum_{c in u, v} sum_g W_cg phi_ic(g) m_c(g, t)
(W the basis quadrature; the vertical wind is not measured, its mean deviation is 0).
Limitation: the wind the rest of romexp uses is ubar + Phi a_hat, so the part of the GP field
outside the span of the modes (small scales, structure the modes cannot carry) is lost, and
between measurements a_hat relaxes with the time kernel, not with the flow model.

Cost (plain NumPy/SciPy rather than scikit-learn: sklearn's GaussianProcessRegressor would
evaluate the (G, n) cross-kernel on the grid at every step and refactor from scratch, while
the separable kernel gives the projection directly). For a point j the projected spatial
kernel b_cj = s2 sum_g W_c phi_c(g) k_s(g, x_j) (r,) is computed once when the point arrives
(the kernel factorises in x, y, z: O(G r)), and cached by position (fixed sensors recur every
step); the Gram matrix of the kept points is kept between steps (new rows only); per step
a Cholesky of n <= max_points and a_hat = sum_c B_c^T (k_t(t - t_j) alpha_c), O(n r).
The tests check it against the dense GP formula and scikit-learn's regressor.
"""

from __future__ import annotations

import numbers

import numpy as np
import scipy.linalg

from romexp.conventions import HOUR, KM
from romexp.estimators.noise import representation_std
from romexp.interfaces import FlowModel, Observation

JITTER = 1e-8


class GPCorrection:
    """GP regression of the measured deviations, projected on the modes (module docstring)."""

    uses_truth = False
    length_scale_km: float | None
    length_scale_alt_km: float | None
    time_scale_h: float | None
    window_h: float
    max_points: int
    signal_std_mps: float | None

    def __init__(
        self,
        length_scale_km: float | None = 300.0,
        length_scale_alt_km: float | None = 2.0,
        time_scale_h: float | None = 6.0,
        window_h: float = 6.0,
        max_points: int = 300,
        signal_std_mps: float | None = None,
    ):
        for name, val in (
            ("length_scale_km", length_scale_km),
            ("length_scale_alt_km", length_scale_alt_km),
            ("time_scale_h", time_scale_h),
            ("window_h", window_h),
        ):
            if val is None and name != "window_h":
                continue
            if not (isinstance(val, numbers.Real) and np.isfinite(val) and val > 0):
                raise ValueError(f"estimator.{name}={val!r}: must be a positive number")
        if isinstance(max_points, bool) or not isinstance(max_points, numbers.Integral) or max_points < 1:
            raise ValueError(f"estimator.max_points={max_points!r}: must be an integer >= 1")
        if signal_std_mps is not None and not (np.isfinite(signal_std_mps) and signal_std_mps > 0):
            raise ValueError(f"estimator.signal_std_mps={signal_std_mps!r}: must be > 0 or null (from the model)")
        self.length_scale_km = None if length_scale_km is None else float(length_scale_km)
        self.length_scale_alt_km = None if length_scale_alt_km is None else float(length_scale_alt_km)
        self.time_scale_h = None if time_scale_h is None else float(time_scale_h)
        self.window_h = float(window_h)
        self.max_points = int(max_points)
        self.signal_std_mps = signal_std_mps

    # ------------------------------------------------------------------ setup
    def reset(self, model: FlowModel, a0: np.ndarray, P0: np.ndarray, dt: float) -> None:
        """a0, P0 are not used: the GP's prior is the basis mean (a = 0) with covariance s2 k."""
        basis = model.basis_
        self.basis_ = basis
        self.l_, self.lz_, self.tau_ = gp_scales(self, model)
        self.window_s_ = self.window_h * HOUR
        comps = tuple(basis.components)
        W = basis.quadrature
        self.PhiW_ = [basis.modes[:, comps.index(c)] * W[comps.index(c)][None] for c in ("u", "v")]  # (r, z, y, x)
        self.signal_var_ = (
            float(self.signal_std_mps) ** 2 if self.signal_std_mps is not None else signal_variance(model)
        )
        r = basis.n_modes
        self.X_ = np.zeros((0, 3))
        self.T_ = np.zeros(0)
        self.D_ = np.zeros((0, 2))
        self.noise_ = np.zeros(0)
        self.B_ = np.zeros((0, 2, r))
        self.K_ = np.zeros((0, 0))
        self.cache_: dict = {}

    def spatial_kernel(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        """k_s (n, m) between positions A (n, 3) and B (m, 3), without s2."""
        d = A[:, None, :] - B[None, :, :]
        return np.exp(-0.5 * ((d[..., 0] ** 2 + d[..., 1] ** 2) / self.l_**2 + d[..., 2] ** 2 / self.lz_**2))

    def time_kernel(self, dt: np.ndarray) -> np.ndarray:
        return np.exp(-0.5 * (np.asarray(dt, float) / self.tau_) ** 2)

    def _projected(self, p: np.ndarray) -> np.ndarray:
        """(2, r): s2 <k_s(., p) e_c, phi_i> for c = u, v (cached by position)."""
        key = p.tobytes()
        out = self.cache_.get(key)
        if out is None:
            g = self.basis_.grid
            kx = np.exp(-0.5 * (g.x - p[0]) ** 2 / self.l_**2)
            ky = np.exp(-0.5 * (g.y - p[1]) ** 2 / self.l_**2)
            kz = np.exp(-0.5 * (g.z - p[2]) ** 2 / self.lz_**2)
            out = self.signal_var_ * np.stack([np.einsum("izyx,z,y,x->i", P, kz, ky, kx) for P in self.PhiW_])
            if len(self.cache_) < 4 * self.max_points:
                self.cache_[key] = out
        return out

    # ------------------------------------------------------------------- step
    def _add(self, obs: Observation) -> None:
        keep = np.flatnonzero(obs.t - self.T_ <= self.window_s_)
        pos = np.asarray(obs.positions, float).reshape(-1, 3)
        p = pos.shape[0] if np.size(obs.y) else 0
        n_old = keep.size
        n_keep_old = max(0, min(n_old, self.max_points - p))
        keep = keep[n_old - n_keep_old :]
        pos, D = (
            pos[max(0, p - self.max_points) : p],
            np.asarray(obs.y, float).reshape(-1, 2)[max(0, p - self.max_points) :],
        )
        Xo, To = self.X_[keep], self.T_[keep]
        Tn = np.full(pos.shape[0], float(obs.t))
        Kon = self.spatial_kernel(Xo, pos) * self.time_kernel(To[:, None] - Tn[None])
        Knn = self.spatial_kernel(pos, pos)
        self.K_ = np.block([[self.K_[np.ix_(keep, keep)], Kon], [Kon.T, Knn]])
        self.X_ = np.vstack([Xo, pos])
        self.T_ = np.concatenate([To, Tn])
        self.D_ = np.vstack([self.D_[keep], D])
        self.noise_ = np.concatenate([self.noise_[keep], np.full(pos.shape[0], float(obs.noise_std) ** 2)])
        Bn = np.stack([self._projected(q) for q in pos]) if pos.shape[0] else np.zeros((0,) + self.B_.shape[1:])
        self.B_ = np.concatenate([self.B_[keep], Bn])

    def step(self, obs: Observation) -> np.ndarray:
        self._add(obs)
        r = self.basis_.n_modes
        n = self.T_.size
        if n == 0:
            return np.zeros(r)
        s2 = self.signal_var_
        A = s2 * self.K_
        jitter = JITTER * s2
        for _ in range(4):
            try:
                cf = scipy.linalg.cho_factor(A + np.diag(self.noise_ + jitter), lower=True, check_finite=False)
                break
            except np.linalg.LinAlgError:
                jitter *= 10.0
        else:
            raise np.linalg.LinAlgError("GP: the Gram matrix of the measured points is not positive definite")
        alpha = scipy.linalg.cho_solve(cf, self.D_, check_finite=False)  # (n, 2)
        w = self.time_kernel(obs.t - self.T_)[:, None] * alpha  # (n, 2)
        return np.einsum("nc,nci->i", w, self.B_)

    @property
    def n_points_(self) -> int:
        return int(self.T_.size)


def gp_scales(gp: GPCorrection, model) -> tuple[float, float, float]:
    """(l, l_z, tau) in m, m, s: the configured ones, a null one from ``model.error_scales_``."""
    given = (gp.length_scale_km, gp.length_scale_alt_km, gp.time_scale_h)
    scales = getattr(model, "error_scales_", None)
    if any(v is None for v in given) and not scales:
        raise ValueError(
            "estimator=gp: length_scale_km / length_scale_alt_km / time_scale_h = null take the "
            "training error's correlation scales, which this flow model does not provide "
            f"({type(model).__name__}: an anchored model with error modes on a uniform "
            "horizontal grid does); set the three scales"
        )
    keys = ("length_m", "length_alt_m", "time_s")
    units = (KM, KM, HOUR)
    assert scales is not None or all(v is not None for v in given)  # refused above otherwise
    out = [float(scales[k]) if v is None else v * u for v, k, u in zip(given, keys, units)]  # type: ignore[index]  # scales is set when a v is None
    return out[0], out[1], out[2]


def signal_variance(model) -> float:
    """s2 (m2 s-2) of the module docstring from the model's coefficient covariance and basis."""
    basis = model.basis_
    comps = tuple(basis.components)
    P = getattr(model, "coeff_cov_", None)
    P = np.diag(np.asarray(basis.energies, float)) if P is None else np.asarray(P, float)
    vol = basis.grid.cell_volume / basis.grid.volume
    var = []
    for c in ("u", "v"):
        phi = basis.modes[:, comps.index(c)].reshape(basis.n_modes, -1)  # (r, G)
        M = (phi * vol.reshape(-1)) @ phi.T  # <phi_i,c phi_j,c>_vol
        var.append(float(np.trace(M @ P)))
    return float(np.mean(var) + representation_std(basis) ** 2)
