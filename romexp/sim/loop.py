"""The closed loop (paper Sec. III-IV): estimate, forecast, plan, apply the first input.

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
from typing import cast

import numpy as np
import xarray as xr

from romexp import interrupts
from romexp.console import track
from romexp.data.contract import FlowData, require_forecast
from romexp.estimators.noise import initial_covariance
from romexp.interfaces import AnchoredFlowModel, Estimator, FlowModel, Planner, PlanResult, planner_steps
from romexp.kernels import jit_clock
from romexp.sim.backends import DirectTruth, TabulatedTruth
from romexp.sim.domain import log_domain_exit
from romexp.sim.result import ClosedLoopResult
from romexp.sim.scenario import Scenario
from romexp.sim.step import decide, observation, planning_context
from romexp.sim.trajectory import frame_of
from romexp.sim.truth import TrueWind
from romexp.threads import single_thread_blas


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
    N = planner_steps(planner, dt)  # the planner's own step count (romexp.planners.horizon)
    z_lo, z_hi = scenario.altitude_bounds(grid)
    sensors = scenario.sensor_positions(grid)
    truth_span = data.test if getattr(planner, "uses_truth", False) else None  # planner.wind=truth
    planner.setup(
        planning_context(model, scenario, N, truth_span, basis=None if pbasis is None else pbasis.basis, t0=t0)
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
        sim: TabulatedTruth | DirectTruth
        if truth == "tabulated":
            sim = TabulatedTruth(wind, basis, sensors, scenario.agent_is_sensor, ref)
        elif truth == "direct":
            sim = DirectTruth(wind, basis, sensors, scenario.agent_is_sensor, ref)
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
    costs = getattr(planner, "cost", None)  # a CostSettings (romexp.planners.costs) for the optimising planners
    result.cost_weights = {
        k: float(getattr(costs, k))
        for k in ("w_p", "w_u", "length_scale_km")
        if isinstance(getattr(costs, k, None), (int, float))
    }
    return result
