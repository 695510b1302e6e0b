"""Baseline planners: the floor (hold altitude) and a greedy station seeker.

``HoldPlanner``: u = 0 over the horizon, predicted positions by Euler with the forecast wind.

``GreedyPlanner`` (the Balloon Learning Environment's StationSeeker idea, one-step greedy):
at each step of the horizon, among ``n_candidates`` altitudes evenly spread over the band
reachable within one step, [z - u_max dt, z + u_max dt] clipped to [z_min, z_max], it goes to
the one whose forecast wind (coefficients of that step; row 0 = the current time) has the
largest velocity made good toward the target,
    score(z') = v_h(x, y, z') . d,      d = (x_ref - x_h) / ||x_ref - x_h||
(= speed x cosine of the angle between wind and target direction: a fast wind pointing
roughly at the target beats a slow one pointing straight at it; this is the rate at which
the distance shrinks). Inside the target radius, if ``calm_inside`` (default True), the
score is -speed instead (stay where the wind is weakest, as station keeping wants).
Ties (within ``tie_mps``) go to the smallest |u|. The command is u = (z' - z) / dt, within
the actuator's bounds at z and the altitude band (``context.actuator``, ``romexp.sim.actuator``:
the reachable band is [z + u_lo(z) dt, z + u_hi(z) dt]; a discrete actuator's candidates are
the altitudes its commands {down, stay, up} reach, and the input is passed through
``actuator.apply``, so only commands come out; None = the symmetric |u| <= u_max).
``search="column"`` samples the whole band instead and heads for the best altitude at up to
full rate (closer to BLE's StationSeeker, which looks at the whole forecast column; the
one-step ``"step"`` search is the default asked for, and it stays in a local optimum of the
score over altitude). The rest of the horizon repeats the rule along the predicted path, so
the plan is the greedy closed loop under the forecast.

Both take ``wind`` "forecast" | "truth" (``romexp.planners.truth``: plan in the true wind of the
test span, the forecast passed in ignored). Both planners never raise from ``plan``: on non-finite
inputs they return ``success=False`` with u = 0 and a rollout using the mean wind.
"""

from __future__ import annotations

import math
import time

import numpy as np

from romexp.interfaces import PlanningContext, PlanResult
from romexp.planners.checks import check_choice, check_float, check_int
from romexp.planners.horizon import Horizon, check_horizon_h
from romexp.planners.truth import TruthWind, check_wind
from romexp.planners.wind import WindInterpolant
from romexp.sim.actuator import Symmetric


def horizon_coeffs(coeffs, r: int, n: int) -> np.ndarray:
    """The first ``n`` rows of forecast coefficients (n + 1, r), the last row repeated when fewer."""
    C = np.asarray(coeffs, float)
    if C.ndim != 2 or C.shape[1] != r:
        raise ValueError(f"coeffs must be (N + 1, {r}), got {C.shape}")
    if C.shape[0] < n:
        C = np.vstack([C, np.repeat(C[-1:], n - C.shape[0], axis=0)])
    return C[:n]


class _BaselineBase(Horizon):
    horizon_h: float

    def __init__(self, horizon_h: float = 6.0, spline_degree: int = 3, wind: str = "forecast") -> None:
        self.horizon_h = check_horizon_h(horizon_h)
        self.spline_degree = check_int("spline_degree", spline_degree, 1, 3)
        self.wind = check_wind(wind)

    @property
    def uses_truth(self) -> bool:
        """``wind="truth"``: it plans in the true wind of the test span (``romexp.planners.truth``)."""
        return self.wind == "truth"

    def setup(self, context: PlanningContext, wind: WindInterpolant | None = None) -> None:
        context, self.truth_ = TruthWind.for_planner(self.wind, context)
        if self.truth_ is not None:
            wind = None  # the truth's own basis
        self.context = context
        self.N = int(context.n_steps)
        self.dt = float(context.dt)
        self.z_min, self.z_max, self.u_max = float(context.z_min), float(context.z_max), float(context.u_max)
        self.target = np.asarray(context.target, float)[:2]
        self.radius = float(context.radius)
        self.actuator = context.actuator if context.actuator is not None else Symmetric(self.u_max)
        self.interpolant = wind if wind is not None else WindInterpolant.build(context.basis, degree=self.spline_degree)
        self.r = self.interpolant.n_modes
        self._roll = self.interpolant.rollout_function(self.N, self.dt)

    def _coeffs(self, coeffs) -> np.ndarray:
        return horizon_coeffs(coeffs, self.r, self.N)

    def _positions(self, x0, u, C) -> np.ndarray:
        X = np.asarray(self._roll(x0, u[None, :], np.ascontiguousarray(C.T)))
        return np.vstack([x0.reshape(1, 3), X.T])

    def _final_km(self, x: np.ndarray) -> float:
        """Predicted horizontal distance to the target at the horizon end (km), for information."""
        return float(np.hypot(*(x[-1, :2] - self.target)) / 1e3)

    def plan(self, x0: np.ndarray, t: float, coeffs: np.ndarray) -> PlanResult:
        t0 = time.perf_counter()
        if self.truth_ is not None:  # wind="truth": the forecast passed in is ignored
            coeffs = self.truth_.at(t, self.dt, self.N)
        try:
            x0 = np.asarray(x0, float).reshape(3)
            C = self._coeffs(coeffs)
            if not (np.all(np.isfinite(x0)) and np.all(np.isfinite(C))):
                raise FloatingPointError("non-finite x0 or coeffs")
            u, x = self._plan(x0, C)
            # cost stays NaN: the baselines optimise nothing comparable to the MPC cost
            return PlanResult(
                u=u,
                x=x,
                success=True,
                solve_time_s=time.perf_counter() - t0,
                iterations=0,
                message="ok",
                info={"final_distance_km": self._final_km(x)},
            )
        except Exception as exc:  # never raise into the closed loop
            try:
                x0f = np.nan_to_num(np.asarray(x0, float).reshape(3))
                u = np.zeros(self.N)
                x = self._positions(x0f, u, np.zeros((self.N, self.r)))
            except Exception:
                u = np.zeros(self.N)
                x = np.repeat(np.nan_to_num(np.asarray(x0, float)).reshape(1, 3), self.N + 1, axis=0)
            return PlanResult(
                u=u,
                x=x,
                success=False,
                solve_time_s=time.perf_counter() - t0,
                message=f"{type(exc).__name__}: {exc}",
                info={"fallback": True},
            )

    def _plan(self, x0: np.ndarray, C: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover
        raise NotImplementedError


class HoldPlanner(_BaselineBase):
    """Hold the altitude: u = 0 (the floor every planner must beat)."""

    def _plan(self, x0, C):
        u = np.zeros(self.N)
        return u, self._positions(x0, u, C)


class GreedyPlanner(_BaselineBase):
    """One-step greedy altitude choice by velocity made good toward the target (module docstring)."""

    def __init__(
        self,
        horizon_h: float = 6.0,
        n_candidates: int = 11,
        calm_inside: bool = True,
        tie_mps: float = 1e-3,
        search: str = "step",
        spline_degree: int = 3,
        wind: str = "forecast",
    ) -> None:
        super().__init__(horizon_h=horizon_h, spline_degree=spline_degree, wind=wind)
        self.n_candidates = check_int("n_candidates", n_candidates, 2)
        self.search = check_choice("search", search, ("step", "column"))
        self.calm_inside = bool(calm_inside)
        self.tie_mps = check_float("tie_mps", tie_mps, 0.0, strict=False)

    def setup(self, context: PlanningContext, wind: WindInterpolant | None = None) -> None:
        super().setup(context, wind)
        self._levels = self.interpolant.function.map(self.n_candidates)

    def choose(self, x: np.ndarray, a: np.ndarray) -> float:
        """The greedy input u (m/s) at position x (3,) for coefficients a (r,)."""
        u_lo, u_hi = (float(b) for b in self.actuator.bounds(x[2]))
        if self.search == "column":
            lo, hi = self.z_min, self.z_max
        else:
            lo, hi = max(self.z_min, x[2] + u_lo * self.dt), min(self.z_max, x[2] + u_hi * self.dt)
        if hi < lo:  # outside the band: head back into it
            lo = hi = min(max(x[2], self.z_min), self.z_max)
        if self.actuator.discrete and self.search == "step":  # the altitudes its commands reach
            zs = np.unique(np.clip(x[2] + self.dt * self.actuator.commands(x[2]), lo, hi))
        else:
            zs = np.linspace(lo, hi, self.n_candidates)
        if lo <= x[2] <= hi:
            zs = np.unique(np.append(zs, x[2]))
        n = zs.size
        P = np.vstack([np.full(n, x[0]), np.full(n, x[1]), zs])
        if n == self.n_candidates:
            W = np.asarray(self._levels(P, np.repeat(a[:, None], n, axis=1)))
        else:
            W = np.asarray(self.interpolant.function.map(n)(P, np.repeat(a[:, None], n, axis=1)))
        d = self.target - x[:2]
        dist = math.hypot(d[0], d[1])
        if self.calm_inside and dist <= self.radius:
            score = -np.hypot(W[0], W[1])
        else:
            score = (d / max(dist, 1e-9)) @ W
        u = (zs - x[2]) / self.dt
        good = score >= score.max() - self.tie_mps
        k = np.flatnonzero(good)[np.argmin(np.abs(u[good]))]
        return float(self.actuator.apply(u[k], x[2]))

    def _plan(self, x0, C):
        u = np.zeros(self.N)
        x = np.empty((self.N + 1, 3))
        x[0] = x0
        for i in range(self.N):
            u[i] = self.choose(x[i], C[i])
            v = np.asarray(self.interpolant.function(x[i], C[i])).ravel()
            x[i + 1] = x[i] + self.dt * np.array([v[0], v[1], u[i]])
            # a discrete command may overshoot the band: the altitude stops at it (as in the loop)
            x[i + 1, 2] = min(max(x[i + 1, 2], min(x[i, 2], self.z_min)), max(x[i, 2], self.z_max))
        return u, x
