"""Station-keeping costs of a planned path, shared by the planners (pure functions on arrays).

Both costs are sums over the states x_0..x_N of a path and its inputs u_0..u_{N-1}:
    J = sum_{i=0}^{N} q_i l(x_h,i) + (w_u / N) sum_{i<N} (u_i / u_max)^2
``quadratic`` (the seed paper's, normalised exactly as the SQP's, romexp/conf/planner/sqp.yaml):
    l(x_h) = ||x_h - x_ref||^2 / L^2,   q_i = w_p / N (i < N),   q_N = w_terminal
    (the i = 0 term is a constant, kept in J as the SQP does).
``twr`` (what TWR50 scores: the fraction of the states x_1..x_N outside the station radius R):
    l(x_h) = out(d) + w_shape (d - R)_+ / L,   d = ||x_h - x_ref||,
    q_0 = 0,   q_i = 1 / N (1 <= i < N),   q_N = 1 / N + w_terminal
    with out(d) = 1[d > R] exactly (for dynamic programming) or, for a gradient-based NLP, the
    smooth sigma((d - R) / s) (``outside(d, R, smooth=s)``, the logistic function). The small
    linear shaping term w_shape (d - R)_+ / L ranks paths that stay outside the whole horizon
    (the indicator alone is flat there); w_terminal weights being inside at the horizon's end,
    i.e. the time after it.
Smoothed for a gradient-based NLP (``smooth`` = s > 0, ``twr_terms``): the whole l is C-infinity,
    l(e) = sigma(t) + w_shape (s / L) softplus(t),   t = (d_s - R) / s,   d_s = sqrt(||e||^2 + (s/10)^2)
(softplus(t) = log(1 + e^t), so s softplus(t) -> (d - R)_+ and sigma -> 1[d > R] as s -> 0; the
regularised distance d_s removes the cone of ||e|| at the target and moves the radius by
s^2 / (200 R), 10 m at s = 10 km, R = 50 km).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from scipy.special import expit

from romexp.planners.checks import check_choice, check_float

COSTS = ("quadratic", "twr")


def outside(d, radius: float, smooth: float = 0.0) -> np.ndarray:
    """1[d > R] (``smooth`` = 0), else sigma((d - R) / smooth) with sigma the logistic function."""
    d = np.asarray(d, float)
    if smooth <= 0:
        return (d > radius).astype(float)
    return expit((d - radius) / smooth)


def twr_terms(e, radius: float, smooth: float, shape: float, order: int = 0):
    """The smoothed TWR position cost l (module docstring) at offsets e (n, 2) from the target and,
    for ``order`` >= 1, dl/de (n, 2), for ``order`` 2 also d2l/de2 (n, 2, 2) and the same Hessian
    with its eigenvalues clipped at 0 (the generalised Gauss-Newton curvature).

    Units: e, ``radius`` and ``smooth`` (> 0) in one length unit, ``shape`` (= w_shape / L) per
    that unit. Derivatives: with a = dl/dd = sigma'(t) / s + shape sigma(t) and
    a' = sigma''(t) / s^2 + shape sigma'(t) / s, dl/de = a e / d_s and
    d2l/de2 = a' n n' + (a / d_s) (I - n n'), n = e / d_s; its eigenvalues are a / d_s > 0 (along
    the tangent) and a' |n|^2 + (a / d_s)(1 - |n|^2) (along n; a' < 0 just outside the radius).
    """
    e = np.asarray(e, float)
    d = np.sqrt(np.sum(e * e, axis=-1) + (0.1 * smooth) ** 2)
    t = (d - radius) / smooth
    sig = outside(d, radius, smooth)
    ell = sig + shape * smooth * np.logaddexp(0.0, t)
    if order == 0:
        return ell
    s1 = sig * (1.0 - sig)  # sigma'(t)
    a = s1 / smooth + shape * sig
    g = (a / d)[..., None] * e
    if order == 1:
        return ell, g
    a1 = s1 * (1.0 - 2.0 * sig) / smooth**2 + shape * s1 / smooth
    n = e / d[..., None]
    nn = n[..., :, None] * n[..., None, :]
    eye = np.eye(2)
    H = a1[..., None, None] * nn + (a / d)[..., None, None] * (eye - nn)
    # eigen-decomposition of H: the tangent t = n-perp is an eigenvector (eigenvalue a / d); in the
    # plane the radial direction n has a1 |n|^2 + (a / d) (1 - |n|^2) (|n| < 1 by the regularisation)
    m2 = np.sum(n * n, axis=-1)
    lam_r = a1 * m2 + (a / d) * (1.0 - m2)
    P = nn / np.where(m2 > 0, m2, 1.0)[..., None, None]  # projector onto n (0 when e = 0)
    Hp = np.maximum(lam_r, 0.0)[..., None, None] * P + (a / d)[..., None, None] * (eye - P)
    return ell, g, H, Hp


@dataclass(frozen=True)
class StationCost:
    """The cost J of the module docstring for a horizon of N steps (SI: m, m/s)."""

    kind: str
    n_steps: int
    target: np.ndarray
    radius: float
    u_max: float
    w_p: float = 1.0
    w_u: float = 0.05
    w_terminal: float = 2.0
    length_scale: float = 100e3
    w_shape: float = 0.1
    smooth: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in COSTS:
            raise ValueError(f"cost={self.kind!r}: one of {', '.join(COSTS)}")
        for key in ("w_p", "w_u", "w_terminal", "w_shape", "smooth"):
            if not (np.isfinite(getattr(self, key)) and getattr(self, key) >= 0):
                raise ValueError(f"{key}={getattr(self, key)!r}: must be a number >= 0")
        if not (self.n_steps >= 1 and self.u_max > 0 and self.length_scale > 0 and self.radius > 0):
            raise ValueError("need n_steps >= 1, u_max > 0, length_scale > 0 and radius > 0")

    @property
    def weights(self) -> np.ndarray:
        """q_0..q_N."""
        N = self.n_steps
        q = np.full(N + 1, (self.w_p if self.kind == "quadratic" else 1.0) / N)
        if self.kind == "quadratic":
            q[N] = self.w_terminal
        else:
            q[0] = 0.0
            q[N] = 1.0 / N + self.w_terminal
        return q

    def position(self, xh) -> np.ndarray:
        """l(x_h) at horizontal positions (..., 2) m."""
        e = np.asarray(xh, float)[..., :2] - np.asarray(self.target, float)[:2]
        if self.kind == "quadratic":
            return np.sum(e * e, axis=-1) / self.length_scale**2
        if self.smooth > 0:
            return twr_terms(e, self.radius, self.smooth, self.w_shape / self.length_scale)
        d = np.hypot(e[..., 0], e[..., 1])
        return (
            outside(d, self.radius, self.smooth) + self.w_shape * np.maximum(d - self.radius, 0.0) / self.length_scale
        )

    def effort(self, u) -> np.ndarray:
        """(w_u / N) (u / u_max)^2 per input."""
        return (self.w_u / self.n_steps) * (np.asarray(u, float) / self.u_max) ** 2

    def total(self, x: np.ndarray, u: np.ndarray) -> float:
        """J of a path x (N + 1, >= 2) under inputs u (N,)."""
        x = np.asarray(x, float)
        return float(self.weights @ self.position(x[:, :2]) + np.sum(self.effort(u)))


@dataclass(frozen=True, kw_only=True)
class CostSettings:
    """The station-keeping cost's settings, one object for every planner that optimises one
    (``planner.cost``: the config group ``planner/cost``, options ``quadratic`` and ``twr``).

    ``kind`` "quadratic" | "twr" (module docstring); weights ``w_p`` (quadratic: the mean squared
    distance / L^2), ``w_u`` (effort (u / u_max)^2, horizon average), ``w_terminal`` (the end
    point), all >= 0; ``length_scale_km`` L (> 0); ``w_shape`` (>= 0, twr: + w_shape (d - R)_+ / L);
    ``smooth_km`` (> 0, twr in a gradient-based planner: the logistic's width s; the dynamic
    programs use the exact indicator).
    """

    kind: str = "quadratic"
    w_p: float = 1.0
    w_u: float = 0.05
    w_terminal: float = 2.0
    length_scale_km: float = 100.0
    w_shape: float = 0.1
    smooth_km: float = 10.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "kind", check_choice("cost", self.kind, COSTS))
        for key in ("w_p", "w_u", "w_terminal", "w_shape"):
            object.__setattr__(self, key, check_float(key, getattr(self, key), 0.0, strict=False))
        for key in ("length_scale_km", "smooth_km"):
            object.__setattr__(self, key, check_float(key, getattr(self, key), 0.0, strict=True))

    def station_cost(self, n_steps: int, target, radius: float, u_max: float, smooth: bool = False) -> StationCost:
        """The cost J of an N-step horizon (SI); ``smooth``: the smoothed TWR indicator (``smooth_km``)."""
        return StationCost(
            kind=self.kind,
            n_steps=n_steps,
            target=np.asarray(target, float),
            radius=float(radius),
            u_max=float(u_max),
            w_p=self.w_p,
            w_u=self.w_u,
            w_terminal=self.w_terminal,
            length_scale=self.length_scale_km * 1e3,
            w_shape=self.w_shape,
            smooth=self.smooth_km * 1e3 if smooth else 0.0,
        )


def resolve_cost(value, key: str = "cost") -> CostSettings:
    """``planner.cost`` as a ``CostSettings``: one already, a kind ("quadratic", "twr": the other
    settings at their defaults) or a mapping of its fields (a ``_target_`` key is ignored)."""
    if isinstance(value, CostSettings):
        return value
    if isinstance(value, str):
        return CostSettings(kind=check_choice(key, value, COSTS))
    if isinstance(value, dict) or (hasattr(value, "keys") and hasattr(value, "items")):
        known = {f.name for f in fields(CostSettings)}
        items = {str(k): v for k, v in value.items() if str(k) != "_target_"}
        unknown = sorted(set(items) - known)
        if unknown:
            raise ValueError(f"{key} must be a mapping of {', '.join(sorted(known))}, got {', '.join(unknown)}")
        return CostSettings(**items)
    raise ValueError(f"{key} must be one of {', '.join(COSTS)} or a mapping of the cost settings, got {value!r}")
