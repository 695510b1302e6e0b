"""The closed loop (paper Sec. III-IV): estimate, forecast, plan, apply the first input.

At each sampling instant t_k = k dt, k = 0..K-1:
1. sensors (fixed ones and, optionally, the agent) measure the TRUE horizontal wind plus
   Gaussian noise; y = measurement - ubar(x_s), C = modes at x_s;
2. the estimator assimilates it: a_hat_k;
3. the flow model forecasts a_hat over the horizon (N + 1, r);
4. the planner plans u_{k..k+N-1}; if it fails or returns non-finite inputs, the loop falls
   back to the previous plan shifted by one step, else to u = 0, and counts a solver failure;
5. u_k = clip(plan[0], +-u_max) is applied for dt while the agent is advected by the TRUE
   wind (RK4 with ``scenario.substeps`` substeps; altitude kept within bounds).
Leaving the horizontal data domain is allowed: the wind is then read at the nearest face of
the grid box and the step is flagged out of domain.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import xarray as xr

from romexp.data.contract import FlowData
from romexp.data.interp import TrilinearWeights
from romexp.estimators.noise import initial_covariance
from romexp.interfaces import Estimator, FlowModel, Observation, Planner, PlanningContext, PlanResult
from romexp.sim.scenario import Scenario
from romexp.sim.truth import TrueWind


@dataclass
class ClosedLoopResult:
    """Per-step records of one closed loop; arrays over steps k = 0..K (positions) or 0..K-1."""

    t: np.ndarray            # (K + 1,) s
    x: np.ndarray            # (K + 1, 3) m
    u: np.ndarray            # (K,) m/s applied
    v_true: np.ndarray       # (K, 3) true wind at the agent at t_k
    v_pred: np.ndarray       # (K, 3) estimated wind at the agent at t_k
    field_rmse: np.ndarray   # (K,) m/s, estimated vs true horizontal wind field
    solve_time: np.ndarray   # (K,) s
    success: np.ndarray      # (K,) bool
    in_domain: np.ndarray    # (K + 1,) bool
    a_hat: np.ndarray        # (K, r)
    a_true: np.ndarray       # (K, r)
    target: np.ndarray       # (2,) m
    radius: float            # m
    u_max: float
    wall_time_s: float = 0.0
    rom_blowups: int = 0
    plans: list = field(default_factory=list)

    def to_dataset(self) -> xr.Dataset:
        k = np.arange(self.u.size)
        kk = np.arange(self.t.size)
        return xr.Dataset(
            {
                "x": ("step_state", self.x[:, 0], {"units": "m"}),
                "y": ("step_state", self.x[:, 1], {"units": "m"}),
                "z": ("step_state", self.x[:, 2], {"units": "m"}),
                "t_state": ("step_state", self.t, {"units": "s"}),
                "in_domain": ("step_state", self.in_domain.astype("i1")),
                "u_z": ("step", self.u, {"units": "m s-1"}),
                "wind_true_u": ("step", self.v_true[:, 0], {"units": "m s-1"}),
                "wind_true_v": ("step", self.v_true[:, 1], {"units": "m s-1"}),
                "wind_pred_u": ("step", self.v_pred[:, 0], {"units": "m s-1"}),
                "wind_pred_v": ("step", self.v_pred[:, 1], {"units": "m s-1"}),
                "field_rmse": ("step", self.field_rmse, {"units": "m s-1"}),
                "solve_time": ("step", self.solve_time, {"units": "s"}),
                "success": ("step", self.success.astype("i1")),
            },
            coords={"step": k, "step_state": kk},
            attrs={"target_x": float(self.target[0]), "target_y": float(self.target[1]),
                   "radius_m": float(self.radius)},
        )


def horizontal_rmse(basis, a_hat: np.ndarray, truth_field: np.ndarray) -> float:
    """Volume-weighted RMS (m/s) of the (u, v) difference between ubar + Phi a_hat and the truth."""
    est = basis.reconstruct(a_hat)
    iu, iv = basis.component_index("u"), basis.component_index("v")
    w = basis.grid.cell_volume / basis.grid.volume
    d2 = (est[iu] - truth_field[iu]) ** 2 + (est[iv] - truth_field[iv]) ** 2
    return float(np.sqrt(np.sum(w * d2) / 2.0))


def _fallback(prev: PlanResult | None, n: int) -> np.ndarray:
    if prev is not None and prev.u.size > 1 and np.all(np.isfinite(prev.u)):
        return np.concatenate([prev.u[1:], prev.u[-1:]])[:n]
    return np.zeros(n)


def planning_context(model: FlowModel, scenario: Scenario, n_steps: int, truth: xr.Dataset | None = None) -> PlanningContext:
    """What a planner needs from a fitted flow model and a scenario."""
    z_lo, z_hi = scenario.altitude_bounds(model.basis_.grid)
    return PlanningContext(basis=model.basis_, dt=scenario.dt, n_steps=n_steps, target=scenario.target(),
                           z_min=z_lo, z_max=z_hi, u_max=scenario.u_max_mps,
                           radius=scenario.radius_km * 1000.0, truth=truth)


def run_closed_loop(data: FlowData, model: FlowModel, estimator: Estimator, planner: Planner,
                    scenario: Scenario, seed: int = 0, progress: bool = False) -> ClosedLoopResult:
    """Simulate the scenario on the test span of ``data`` with a fitted ``model``."""
    rng = np.random.default_rng(seed)
    basis = model.basis_
    grid = basis.grid
    scenario.check_domain(grid)
    truth = TrueWind(data.test, basis.components)
    dt, K = scenario.dt, scenario.n_steps
    N = scenario.horizon_steps(planner.horizon_h)
    z_lo, z_hi = scenario.altitude_bounds(grid)
    sensors = scenario.sensor_positions(grid)
    planner.setup(planning_context(model, scenario, N, data.test))

    r = basis.n_modes
    estimator.reset(model, np.zeros(r), initial_covariance(basis), dt)
    blowups0 = getattr(model, "n_blowups_", 0)

    x = np.empty((K + 1, 3))
    x[0] = scenario.start(grid)
    rec = {k: [] for k in ("u", "vt", "vp", "rmse", "st", "ok", "ah", "at")}
    prev: PlanResult | None = None
    plans = []
    iterator = range(K)
    if progress:
        from tqdm import tqdm
        iterator = tqdm(iterator, desc="closed loop", unit="step", leave=False)
    iu, iv = basis.component_index("u"), basis.component_index("v")
    t_start = time.perf_counter()
    for k in iterator:
        t = k * dt
        pos = np.vstack([sensors, x[k][None]]) if scenario.agent_is_sensor else sensors
        meas = truth.at(pos, t)
        y_true = np.column_stack([meas[:, iu], meas[:, iv]]).reshape(-1)
        y = y_true + scenario.noise_mps * rng.standard_normal(y_true.size)
        ybar, C = basis.measurement_matrix(pos)
        true_field = truth.field(t)
        a_true = basis.project(true_field)
        obs = Observation(t=t, positions=pos, y=y - ybar, C=C, noise_std=scenario.noise_mps,
                          truth_coeffs=a_true if getattr(estimator, "uses_truth", False) else None)
        a_hat = estimator.step(obs)
        if not np.all(np.isfinite(a_hat)):
            a_hat = np.zeros(r)
        coeffs = model.forecast(a_hat, dt, N)
        tic = time.perf_counter()
        try:
            res = planner.plan(x[k].copy(), t, coeffs)
        except Exception as exc:  # a planner bug must not end a night-long sweep
            res = PlanResult(u=np.full(N, np.nan), x=np.full((N + 1, 3), np.nan), success=False,
                             message=f"{type(exc).__name__}: {exc}")
        solve_time = res.solve_time_s or (time.perf_counter() - tic)
        ok = bool(res.success) and res.u.size >= 1 and bool(np.all(np.isfinite(res.u)))
        if not ok:
            res = PlanResult(u=_fallback(prev, N), x=res.x, success=False, message=res.message)
        prev = res
        plans.append(res.u.copy())
        u = float(np.clip(res.u[0], -scenario.u_max_mps, scenario.u_max_mps))
        mean_p, modes_p = basis.horizontal_at(x[k][None])
        vp = np.zeros(3)
        vp[:2] = mean_p[0] + modes_p[0] @ a_hat
        if "w" in basis.components:
            iw = basis.component_index("w")
            tw = TrilinearWeights.at(grid, x[k][None])
            vp[2] = tw(basis.mean[iw])[0] + tw(basis.modes[:, iw]).reshape(-1) @ a_hat
        vt = truth.velocity3(x[k][None], t)[0]
        x[k + 1] = _advance(truth, x[k], u, t, dt, scenario.substeps, z_lo, z_hi, scenario.advect_vertical)
        for key, val in (("u", u), ("vt", vt), ("vp", vp), ("rmse", horizontal_rmse(basis, a_hat, true_field)),
                         ("st", solve_time), ("ok", ok), ("ah", a_hat), ("at", a_true)):
            rec[key].append(val)
    wall = time.perf_counter() - t_start
    return ClosedLoopResult(
        t=np.arange(K + 1) * dt, x=x, u=np.array(rec["u"]), v_true=np.array(rec["vt"]),
        v_pred=np.array(rec["vp"]), field_rmse=np.array(rec["rmse"]), solve_time=np.array(rec["st"]),
        success=np.array(rec["ok"], bool), in_domain=grid.contains(x), a_hat=np.array(rec["ah"]),
        a_true=np.array(rec["at"]), target=scenario.target(), radius=scenario.radius_km * 1000.0,
        u_max=scenario.u_max_mps, wall_time_s=wall,
        rom_blowups=int(getattr(model, "n_blowups_", 0) - blowups0), plans=plans)


def _advance(truth: TrueWind, x: np.ndarray, u: float, t: float, dt: float, n_sub: int,
             z_lo: float, z_hi: float, vertical: bool) -> np.ndarray:
    """RK4 of x' = v_true(x, t) + u e_z over dt; w is used only when ``vertical``."""

    def f(p: np.ndarray, s: float) -> np.ndarray:
        v = truth.velocity3(p[None], s)[0]
        if not vertical:
            v[2] = 0.0
        v[2] += u
        return v

    h = dt / n_sub
    p = x.copy()
    for i in range(n_sub):
        s = t + i * h
        k1 = f(p, s)
        k2 = f(p + 0.5 * h * k1, s + 0.5 * h)
        k3 = f(p + 0.5 * h * k2, s + 0.5 * h)
        k4 = f(p + h * k3, s + h)
        p = p + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        p[2] = min(max(p[2], z_lo), z_hi)
    return p
