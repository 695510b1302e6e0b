"""The closed loop (paper Sec. III-IV): estimate, forecast, plan, apply the first input.

Length: the loop and its two truth paths (tabulated, and the direct reference the tests compare
it with) belong together; the shared navigator step is public for ``romexp.agent``; ~570 lines.

At each sampling instant t_k = t0 + k dt, k = 0..K-1 (t0 the test span's first time):
1. sensors (fixed ones and, optionally, the agent) measure the TRUE horizontal wind plus
   Gaussian noise; y = measurement - ubar(x_s), C = modes at x_s;
2. the estimator assimilates it: a_hat_k;
3. the flow model forecasts a_hat over the horizon (N + 1, r);
4. the planner plans u_{k..k+N-1}; if it fails or returns non-finite inputs, the loop falls
   back to the previous plan shifted by one step, else to u = 0, and counts a solver failure;
5. u_k = actuator.apply(plan[0], z_k) (clip to the altitude's limits, or the nearest
   command; ``romexp.sim.actuator``) is applied for dt while the agent is advected by the TRUE
   wind (RK4 with ``scenario.substeps`` substeps; altitude kept within bounds).
With a flow model anchored on a forecast (``model.anchored``, ``romexp.rom.anchored``) and a test
span carrying a forecast f, the estimation side works on the forecast ERROR e = v_true - f:
the measurement at a sensor minus the forecast there, minus ebar, is C a + noise (trilinear
sampling is linear, so this is exact), the oracle gets the projection of e, and the field RMSE
is v_true vs f + ebar + Phi a_hat; the agent still moves in the TRUE wind; the planner works on
``model.planning_basis(test)`` (forecast modes + error modes, built once per run) with
coefficients [c(t_k + i dt), a_hat forecast] (``romexp.rom.planning_basis``), and the predicted
wind at the agent (gamma_bar) is f + ebar + Phi a_hat. A model with no modes (the forecast
alone) needs no estimation: the estimator is not called. Models that are not anchored ignore
a forecast in the data.
Leaving the horizontal data domain is allowed: the wind is then read at the nearest face of
the grid box and the step is flagged out of domain; the time spent past each face is logged
once per run (``romexp.sim.domain``).

Speed (``truth="tabulated"``, the default; ``truth="direct"`` is the plain reference the
tests compare it with). Everything the loop needs from the true field is linear in it, and
the true field is linear in time between snapshots, so it is tabulated once per run over
the snapshots of the test span and interpolated in time, which is exact:
- a_true(t) = (1 - s) a_i + s a_j with a_n the projection of snapshot n (projection is affine);
- the field RMSE from coefficients: with d_n = ubar - v_n on (u, v) and volume weights w,
  ||ubar + Phi a - v(t)||_w^2 = d(t).W.d(t) + 2 a.(Phi W d(t)) + a.(Phi W Phi^T) a, with
  d(t) = (1 - s) d_i + s d_j, from the tabulated d_n.W.d_n, d_n.W.d_n+1, Phi W d_n, Phi W Phi^T;
- the fixed sensors' truth samples and their measurement rows (ubar and C) per snapshot;
- the agent's truth sample (one scalar trilinear stencil) serves the measurement, the
  recorded v_true and the first RK4 stage.
BLAS is held to one thread for the whole loop (small matrices; see ``romexp.threads``).
"""

from __future__ import annotations

import time
from bisect import bisect_right
from dataclasses import dataclass, field
from typing import cast

import numpy as np
import xarray as xr

from romexp import interrupts
from romexp.console import track
from romexp.data.contract import FlowData, require_forecast
from romexp.data.interp import TrilinearWeights, corners
from romexp.estimators.noise import initial_covariance
from romexp.interfaces import AnchoredFlowModel, Estimator, FlowModel, Observation, Planner, PlanningContext, PlanResult
from romexp.kernels import jit_clock
from romexp.sim.domain import log_domain_exit
from romexp.sim.scenario import Scenario
from romexp.sim.trajectory import frame_of
from romexp.sim.truth import TrueWind
from romexp.threads import single_thread_blas


@dataclass
class ClosedLoopResult:
    """Per-step records of one closed loop; arrays over steps k = 0..K (positions) or 0..K-1."""

    t: np.ndarray  # (K + 1,) s
    x: np.ndarray  # (K + 1, 3) m
    u: np.ndarray  # (K,) m/s applied
    v_true: np.ndarray  # (K, 3) true wind at the agent at t_k
    v_pred: np.ndarray  # (K, 3) estimated wind at the agent at t_k
    field_rmse: np.ndarray  # (K,) m/s, estimated vs true horizontal wind field
    solve_time: np.ndarray  # (K,) s
    success: np.ndarray  # (K,) bool
    in_domain: np.ndarray  # (K + 1,) bool
    a_hat: np.ndarray  # (K, r)
    a_true: np.ndarray  # (K, r)
    target: np.ndarray  # (2,) m
    radius: float  # m
    u_max: float
    wall_time_s: float = 0.0
    rom_blowups: int = 0
    plans: list = field(default_factory=list)
    vertical_advection: bool = False  # the true w moved the agent (scenario.advect_vertical)
    cost_weights: dict = field(default_factory=dict)  # the planner's w_p, w_u, length_scale_km (J_cl)
    out_of_domain: dict = field(default_factory=dict)  # fractions of time past each face (romexp.sim.domain)
    frame: dict = field(default_factory=dict)  # t0, lat0, lon0 of the data (romexp.sim.trajectory.frame_of)
    jit_compile_s: float = 0.0  # numba compiling / loading kernels during the loop (romexp.kernels.jit_clock)

    def to_dataset(self) -> xr.Dataset:
        """The CF trajectory of ``trajectory.nc`` (``romexp.sim.trajectory``)."""
        from romexp.sim.trajectory import trajectory_dataset

        return trajectory_dataset(self)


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


# -- one sampling instant of the navigator (shared with ``romexp.agent``) ------------------------
def observation(
    t: float,
    positions: np.ndarray,
    y: np.ndarray,
    ybar: np.ndarray,
    C: np.ndarray,
    noise_std: float,
    truth_coeffs: np.ndarray | None = None,
) -> Observation:
    """The estimator's observation y - ybar = C a + noise from measurements ``y`` (2p,) (m/s; the
    forecast already subtracted for an anchored model) and the basis rows ``ybar`` (2p,), ``C`` (2p, r)."""
    return Observation(t=t, positions=positions, y=y - ybar, C=C, noise_std=noise_std, truth_coeffs=truth_coeffs)


def compose_coeffs(model: FlowModel, pbasis, a_hat: np.ndarray, t: float, dt: float, n: int) -> np.ndarray:
    """(n + 1, r') planner coefficients at t + i dt: the model's forecast of ``a_hat``, behind the
    forecast coefficients of the planning basis ``pbasis`` (anchored model) when there is one."""
    coeffs = model.forecast(a_hat, dt, n)
    return coeffs if pbasis is None else pbasis.coeffs(t, dt, coeffs)


@dataclass
class Decision:
    """What the navigator decided at one sampling instant."""

    a_hat: np.ndarray  # (r,) estimated coefficients
    plan: PlanResult  # the plan kept (the fallback's when the planner failed)
    ok: bool  # the planner succeeded with finite inputs
    solve_time: float  # s
    u: float  # m/s, the applied speed actuator.apply(plan.u[0], z)


def decide(
    model: FlowModel,
    estimator: Estimator,
    planner: Planner,
    actuator,
    pbasis,
    obs: Observation,
    x: np.ndarray,
    t: float,
    dt: float,
    n: int,
    prev: PlanResult | None,
) -> Decision:
    """Steps 2-5 of the loop (module docstring): estimate (``obs``; r = 0: no estimation),
    compose the coefficients over the horizon, plan, fall back on failure, apply the actuator."""
    r = model.basis_.n_modes
    a_hat = estimator.step(obs) if r else np.zeros(0)
    if not np.all(np.isfinite(a_hat)):
        a_hat = np.zeros(r)
    coeffs = compose_coeffs(model, pbasis, a_hat, t, dt, n)
    tic, jit0 = time.perf_counter(), jit_clock.seconds()
    try:
        res = planner.plan(x.copy(), t, coeffs)
    except Exception as exc:  # a planner bug must not end a night-long sweep
        interrupts.check(exc)  # ... but a signal a compiled solve turned into an error is the interrupt
        res = PlanResult(
            u=np.full(n, np.nan), x=np.full((n + 1, 3), np.nan), success=False, message=f"{type(exc).__name__}: {exc}"
        )
    interrupts.check()  # a solve that swallowed the signal and failed: not a solver failure
    solve_time = res.solve_time_s or (time.perf_counter() - tic)
    # a kernel's first call compiles it (or loads numba's cache): a one-off cost, the run's
    # jit_compile_s, not this step's planning time (romexp.kernels.jit_clock)
    solve_time = max(solve_time - (jit_clock.seconds() - jit0), 0.0)
    ok = bool(res.success) and res.u.size >= 1 and bool(np.all(np.isfinite(res.u)))
    if not ok:
        res = PlanResult(u=_fallback(prev, n), x=res.x, success=False, message=res.message)
    u = float(actuator.apply(res.u[0], x[2]))
    return Decision(a_hat=a_hat, plan=res, ok=ok, solve_time=solve_time, u=u)


def planning_context(
    model: FlowModel, scenario: Scenario, n_steps: int, truth: xr.Dataset | None = None, basis=None, t0: float = 0.0
) -> PlanningContext:
    """What a planner needs from a fitted flow model and a scenario (``basis``: the planning
    basis when it is not the model's, e.g. an anchored model's; ``t0``: the time of step 0, s)."""
    z_lo, z_hi = scenario.altitude_bounds(model.basis_.grid)
    return PlanningContext(
        basis=model.basis_ if basis is None else basis,
        dt=scenario.dt,
        n_steps=n_steps,
        target=scenario.target(),
        z_min=z_lo,
        z_max=z_hi,
        u_max=scenario.u_max,
        radius=scenario.radius_km * 1000.0,
        truth=truth,
        t0=float(t0),
        actuator=scenario.actuator,
    )


def anchoring(model: FlowModel, test: xr.Dataset):
    """(forecast wind, planning basis) of an anchored model on ``test``, else (None, None)."""
    if not getattr(model, "anchored", False):
        return None, None
    from romexp.rom.anchored import MISSING_FORECAST

    require_forecast(test, "test span", MISSING_FORECAST)
    planning_basis = cast(AnchoredFlowModel, model).planning_basis(test)  # anchored: checked above
    return TrueWind(test, model.basis_.components, forecast=True), planning_basis


def run_closed_loop(
    data: FlowData,
    model: FlowModel,
    estimator: Estimator,
    planner: Planner,
    scenario: Scenario,
    seed: int = 0,
    progress: bool = False,
    truth: str = "tabulated",
) -> ClosedLoopResult:
    """Simulate the scenario on the test span of ``data`` with a fitted ``model``.

    ``truth``: "tabulated" (default, fast; module docstring) or "direct" (the reference: the
    full true field interpolated, projected and compared at every step).
    """
    rng = np.random.default_rng(seed)
    basis = model.basis_
    grid = basis.grid
    scenario.check_domain(grid)
    wind = TrueWind(data.test, basis.components)
    ref, pbasis = anchoring(model, data.test)
    t0 = float(wind.times[0])
    dt, K = scenario.dt, scenario.n_steps
    N = scenario.horizon_steps(planner.horizon_h)
    z_lo, z_hi = scenario.altitude_bounds(grid)
    sensors = scenario.sensor_positions(grid)
    planner.setup(
        planning_context(model, scenario, N, data.test, basis=None if pbasis is None else pbasis.basis, t0=t0)
    )

    r = basis.n_modes
    if r:
        estimator.reset(model, np.zeros(r), initial_covariance(basis), dt)
    blowups0 = getattr(model, "n_blowups_", 0)

    x = np.empty((K + 1, 3))
    x[0] = scenario.start(grid)
    rec: dict[str, list] = {k: [] for k in ("u", "vt", "vp", "rmse", "st", "ok", "ah", "at")}
    prev: PlanResult | None = None
    plans = []
    iterator = track(range(K), K, "closed loop", "step", enabled=progress)  # bar or log lines (romexp.console)
    uses_truth = bool(getattr(estimator, "uses_truth", False))
    t_start, jit_start = time.perf_counter(), jit_clock.seconds()
    with single_thread_blas():
        sim: _TabulatedTruth | _DirectTruth
        if truth == "tabulated":
            sim = _TabulatedTruth(wind, basis, sensors, scenario.agent_is_sensor, ref)
        elif truth == "direct":
            sim = _DirectTruth(wind, basis, sensors, scenario.agent_is_sensor, ref)
        else:
            raise ValueError(f"truth={truth!r}: 'tabulated' or 'direct'")
        for k in iterator:
            interrupts.check()  # Ctrl-C / SIGTERM (romexp.interrupts): stop, never a result
            t = t0 + k * dt
            y_true, ybar, C, pos, v_agent = sim.observe(x[k], t)
            y = y_true + scenario.noise_mps * rng.standard_normal(y_true.size)
            a_true = sim.coeffs(t)
            obs = observation(t, pos, y, ybar, C, scenario.noise_mps, a_true if uses_truth else None)
            dec = decide(model, estimator, planner, scenario.actuator, pbasis, obs, x[k], t, dt, N, prev)
            a_hat, prev, ok, solve_time, u = dec.a_hat, dec.plan, dec.ok, dec.solve_time, dec.u
            plans.append(prev.u.copy())
            vp = sim.predicted_wind(x[k], a_hat, t)
            x[k + 1] = sim.advance(x[k], u, t, dt, scenario.substeps, z_lo, z_hi, scenario.advect_vertical, v_agent)
            for key, val in (
                ("u", u),
                ("vt", v_agent),
                ("vp", vp),
                ("rmse", sim.rmse(a_hat, t)),
                ("st", solve_time),
                ("ok", ok),
                ("ah", a_hat),
                ("at", a_true),
            ):
                rec[key].append(val)
    wall = time.perf_counter() - t_start
    result = ClosedLoopResult(
        t=t0 + np.arange(K + 1) * dt,
        x=x,
        u=np.array(rec["u"]),
        v_true=np.array(rec["vt"]),
        v_pred=np.array(rec["vp"]),
        field_rmse=np.array(rec["rmse"]),
        solve_time=np.array(rec["st"]),
        success=np.array(rec["ok"], bool),
        in_domain=grid.contains(x),
        a_hat=np.array(rec["ah"]),
        a_true=np.array(rec["at"]),
        target=scenario.target(),
        radius=scenario.radius_km * 1000.0,
        u_max=scenario.u_max,
        wall_time_s=wall,
        rom_blowups=int(getattr(model, "n_blowups_", 0) - blowups0),
        plans=plans,
    )
    result.out_of_domain = log_domain_exit(result.x, grid)  # logged once per run
    result.frame = frame_of(data.test)
    result.jit_compile_s = jit_clock.seconds() - jit_start
    result.vertical_advection = bool(scenario.advect_vertical)
    result.cost_weights = {
        k: float(getattr(planner, k))
        for k in ("w_p", "w_u", "length_scale_km")
        if isinstance(getattr(planner, k, None), (int, float))
    }
    return result


class _DirectTruth:
    """The reference: every quantity from the full true field at t, as written in the paper.

    With a forecast ``ref`` (anchored model) the estimation side sees the error v_true - f."""

    def __init__(self, wind: TrueWind, basis, sensors: np.ndarray, agent_is_sensor: bool, ref: TrueWind | None = None):
        self.wind, self.basis, self.sensors, self.agent = wind, basis, sensors, agent_is_sensor
        self.ref = ref
        self.iu, self.iv = basis.component_index("u"), basis.component_index("v")

    def _field(self, t: float) -> np.ndarray:
        """The field the basis describes at t: the truth, or its forecast error."""
        f = self.wind.field(t)
        return f if self.ref is None else f - self.ref.field(t)

    def observe(self, xk: np.ndarray, t: float):
        pos = np.vstack([self.sensors, xk[None]]) if self.agent else self.sensors
        meas = self.wind.at(pos, t)
        if self.ref is not None:
            meas = meas - self.ref.at(pos, t)
        y_true = np.column_stack([meas[:, self.iu], meas[:, self.iv]]).reshape(-1)
        ybar, C = self.basis.measurement_matrix(pos)
        return y_true, ybar, C, pos, self.wind.velocity3(xk[None], t)[0]

    def coeffs(self, t: float) -> np.ndarray:
        return self.basis.project(self._field(t))

    def rmse(self, a_hat: np.ndarray, t: float) -> float:
        return horizontal_rmse(self.basis, a_hat, self._field(t))

    def predicted_wind(self, xk: np.ndarray, a_hat: np.ndarray, t: float) -> np.ndarray:
        vp = self._predicted_error(xk, a_hat)
        return vp if self.ref is None else vp + self.ref.velocity3(xk[None], t)[0]

    def _predicted_error(self, xk: np.ndarray, a_hat: np.ndarray) -> np.ndarray:
        basis = self.basis
        mean_p, modes_p = basis.horizontal_at(xk[None])
        vp = np.zeros(3)
        vp[:2] = mean_p[0] + modes_p[0] @ a_hat
        if "w" in basis.components:
            iw = basis.component_index("w")
            tw = TrilinearWeights.at(basis.grid, xk[None])
            vp[2] = tw(basis.mean[iw])[0] + tw(basis.modes[:, iw]).reshape(-1) @ a_hat
        return vp

    def advance(self, xk, u, t, dt, n_sub, z_lo, z_hi, vertical, v_first=None):
        return _advance(self.wind, xk, u, t, dt, n_sub, z_lo, z_hi, vertical)


def _stencil(axes: tuple, p) -> tuple[np.ndarray, np.ndarray]:
    """Trilinear corner indices (8,) into the flattened (z, y, x) grid and weights (8,) of one
    point, in scalar arithmetic: the same numbers and order as ``TrilinearWeights.at``."""
    out = []
    for c, q in zip(axes, (float(p[0]), float(p[1]), float(p[2]))):
        n = len(c)
        q = min(max(q, c[0]), c[-1])
        i = min(max(bisect_right(c, q) - 1, 0), n - 2)
        out.append((i, (q - c[i]) / (c[i + 1] - c[i])))
    (ix, tx), (iy, ty), (iz, tz) = out
    idx, wts = corners(ix, iy, iz, tx, ty, tz, len(axes[1]), len(axes[0]))
    return np.array(idx), np.array(wts)


def grid_axes(grid) -> tuple[list, list, list]:
    """(x, y, z) coordinate lists of a grid, the form ``_stencil`` reads."""
    return grid.x.tolist(), grid.y.tolist(), grid.z.tolist()


def field_at_point(axes: tuple, bracket, F: np.ndarray, p, t: float, slot: list) -> np.ndarray:
    """(3,) wind (u, v, w; absent components 0) at one point ``p`` and time ``t`` of fields ``F``
    (T, nc, G) on the flattened grid of ``axes``: trilinear in space, linear in time by
    ``bracket(t) -> (i, j, s)``; component c goes to slot ``slot[c]``."""
    idx, w = _stencil(axes, p)
    i, j, s = bracket(t)
    vi = F[i][:, idx] @ w
    v = vi if s == 0.0 else (1 - s) * vi + s * (F[j][:, idx] @ w)
    out = np.zeros(3)
    out[slot] = v
    return out


def basis_table(basis) -> np.ndarray:
    """(G, nc, r + 1) basis values per grid point: [mean, mode 1..r] per component."""
    r, nc = basis.n_modes, len(basis.components)
    E = np.concatenate([basis.mean[None], basis.modes], axis=0).reshape(r + 1, nc, -1)
    return np.ascontiguousarray(E.transpose(2, 1, 0))


def basis_at_point(axes: tuple, table: np.ndarray, p) -> np.ndarray:
    """(nc, r + 1) basis values [mean, modes] at one point (trilinear; ``table`` from ``basis_table``)."""
    idx, w = _stencil(axes, p)
    return np.tensordot(w, table[idx], axes=(0, 0))


class _TabulatedTruth:
    """The fast path: per-snapshot tables interpolated in time (exact; module docstring)."""

    def __init__(self, wind: TrueWind, basis, sensors: np.ndarray, agent_is_sensor: bool, ref: TrueWind | None = None):
        self.wind, self.basis, self.agent = wind, basis, agent_is_sensor
        self.ref = ref
        Fv = wind.fields  # (T, nc, z, y, x): the truth, which moves the agent
        F = Fv if ref is None else Fv - ref.fields  # what the basis describes (truth or error)
        T = F.shape[0]
        r = basis.n_modes
        comps = tuple(basis.components)
        iu, iv = comps.index("u"), comps.index("v")
        self.times = wind.times
        self.A = basis.project(F)  # (T, r)
        # field RMSE pieces on (u, v), volume weights
        w = (basis.grid.cell_volume / basis.grid.volume).reshape(-1)
        d = (basis.mean[[iu, iv]][None] - F[:, [iu, iv]]).reshape(T, 2, -1)
        dw = d * w
        Ph = basis.modes[:, [iu, iv]].reshape(r, 2, d.shape[-1])
        self.Dnn = np.einsum("tcg,tcg->t", dw, d)
        self.Dn1 = np.einsum("tcg,tcg->t", dw[:-1], d[1:]) if T > 1 else np.zeros(0)
        self.P = np.einsum("tcg,rcg->tr", dw, Ph)
        self.G = np.einsum("rcg,scg->rs", Ph * w, Ph)
        # fixed sensors: truth samples per snapshot, (u, v) rows; measurement rows
        self.sensors = sensors
        tw = TrilinearWeights.at(wind.grid, sensors)
        samp = tw(F)  # (T, nc, p)
        self.Yf = np.stack([samp[:, iu], samp[:, iv]], axis=-1).reshape(T, -1)  # (T, 2p): u1, v1, ...
        self.ybar_f, self.C_f = basis.measurement_matrix(sensors)
        # point sampling of the truth (agent) and of the basis (agent's row, predicted wind)
        self.axes_t = grid_axes(wind.grid)
        self.axes_b = grid_axes(basis.grid)
        self.same_grid = self.axes_t == self.axes_b
        self.Ft = Fv.reshape(T, len(comps), -1)
        self.Fr = None if ref is None else ref.fields.reshape(T, len(comps), -1)
        self.slot = [("u", "v", "w").index(c) for c in comps]
        self.Bt = basis_table(basis)  # (G, nc, r + 1): [mean, mode 1..r] per component
        self.iu, self.iv = iu, iv
        self.iw = comps.index("w") if "w" in comps else None
        self._last: tuple[np.ndarray, np.ndarray] | None = None  # (x_k, basis values at x_k)

    def _bracket(self, t: float):
        return self.wind._bracket(t)

    def coeffs(self, t: float) -> np.ndarray:
        i, j, s = self._bracket(t)
        return self.A[i].copy() if s == 0.0 else (1 - s) * self.A[i] + s * self.A[j]

    def rmse(self, a_hat: np.ndarray, t: float) -> float:
        i, j, s = self._bracket(t)
        if s == 0.0:
            dd, p = self.Dnn[i], self.P[i]
        else:  # j = i + 1
            dd = (1 - s) ** 2 * self.Dnn[i] + 2 * s * (1 - s) * self.Dn1[i] + s**2 * self.Dnn[j]
            p = (1 - s) * self.P[i] + s * self.P[j]
        a = np.asarray(a_hat, float)
        total = dd + 2.0 * float(a @ p) + float(a @ self.G @ a)
        return float(np.sqrt(max(total, 0.0) / 2.0))

    def truth3(self, p, t: float, fields: np.ndarray | None = None) -> np.ndarray:
        """velocity3 of the truth (or of ``fields``, e.g. the forecast) at one point (3,)."""
        return field_at_point(self.axes_t, self._bracket, self.Ft if fields is None else fields, p, t, self.slot)

    def _basis_at(self, xk: np.ndarray) -> np.ndarray:
        """(nc, r + 1) basis values [mean, modes] at the agent (cached for the step)."""
        if self._last is not None and np.array_equal(self._last[0], xk):
            return self._last[1]
        vals = basis_at_point(self.axes_b, self.Bt, xk)
        self._last = (xk.copy(), vals)
        return vals

    def observe(self, xk: np.ndarray, t: float):
        i, j, s = self._bracket(t)
        yf = self.Yf[i] if s == 0.0 else (1 - s) * self.Yf[i] + s * self.Yf[j]
        v_agent = self.truth3(xk, t)
        if not self.agent:
            return yf.copy(), self.ybar_f, self.C_f, self.sensors, v_agent
        b = self._basis_at(xk)
        y_agent = v_agent[:2] if self.Fr is None else v_agent[:2] - self.truth3(xk, t, self.Fr)[:2]
        y_true = np.concatenate([yf, y_agent])
        ybar = np.concatenate([self.ybar_f, b[[self.iu, self.iv], 0]])
        C = np.vstack([self.C_f, b[[self.iu, self.iv], 1:]])
        return y_true, ybar, C, np.vstack([self.sensors, xk[None]]), v_agent

    def predicted_wind(self, xk: np.ndarray, a_hat: np.ndarray, t: float) -> np.ndarray:
        b = self._basis_at(xk)
        vp = np.zeros(3)
        vp[0] = b[self.iu, 0] + b[self.iu, 1:] @ a_hat
        vp[1] = b[self.iv, 0] + b[self.iv, 1:] @ a_hat
        if self.iw is not None:
            vp[2] = b[self.iw, 0] + b[self.iw, 1:] @ a_hat
        return vp if self.Fr is None else vp + self.truth3(xk, t, self.Fr)

    def advance(self, xk, u, t, dt, n_sub, z_lo, z_hi, vertical, v_first=None):
        """RK4 as ``_advance``, the first stage from ``v_first`` (the truth at (x_k, t))."""
        return _rk4_agent(self.truth3, xk, u, t, dt, n_sub, z_lo, z_hi, vertical, v_first)


def _rk4_agent(
    wind,
    x: np.ndarray,
    u: float,
    t: float,
    dt: float,
    n_sub: int,
    z_lo: float,
    z_hi: float,
    vertical: bool,
    v_first: np.ndarray | None = None,
) -> np.ndarray:
    """RK4 of x' = v_true(x, t) + u e_z over dt in ``n_sub`` substeps, ``wind(p, s) -> (3,)``;
    w is used only when ``vertical``; the altitude is kept in [z_lo, z_hi]; ``v_first`` (the
    truth at (x, t), if already sampled) replaces the first stage's wind evaluation."""

    def f(p: np.ndarray, s: float, v: np.ndarray | None = None) -> np.ndarray:
        v = np.array(wind(p, s) if v is None else v, dtype=float)
        if not vertical:
            v[2] = 0.0
        v[2] += u
        return v

    h = dt / n_sub
    p = np.array(x, dtype=float)
    for i in range(n_sub):
        s = t + i * h
        k1 = f(p, s, v_first if i == 0 else None)
        k2 = f(p + 0.5 * h * k1, s + 0.5 * h)
        k3 = f(p + 0.5 * h * k2, s + 0.5 * h)
        k4 = f(p + h * k3, s + h)
        p = p + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        p[2] = min(max(p[2], z_lo), z_hi)
    return p


def _advance(
    truth: TrueWind, x: np.ndarray, u: float, t: float, dt: float, n_sub: int, z_lo: float, z_hi: float, vertical: bool
) -> np.ndarray:
    """RK4 of x' = v_true(x, t) + u e_z over dt, sampling the truth directly (the reference path)."""
    return _rk4_agent(lambda p, s: truth.velocity3(p[None], s)[0], x, u, t, dt, n_sub, z_lo, z_hi, vertical)
