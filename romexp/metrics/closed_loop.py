"""Metrics of one closed loop, read from a ``ClosedLoopResult``.

How the paper's metrics are read here (all time averages are over the K sampling steps,
rectangle rule, which is exact for the piecewise-constant inputs):
- d_f (km): horizontal distance ||x_h(T_f) - x_ref|| of the final state (the target is a
  point of the horizontal plane, as in the paper's [x_ref, y_ref]).
- gamma_bar: mean over steps of cos(xdot, v_pred) with xdot = v_true(x_k, t_k) + u_k e_z the
  agent's actual velocity and v_pred the estimated wind at the agent; the vertical wind (true
  and estimated) enters only when it moves the agent (``scenario.advect_vertical``), else
  xdot = (u_true, v_true, u_k) and v_pred = (u_pred, v_pred, 0); steps where either vector
  vanishes are skipped.
- u_rms (m/s): sqrt(mean_k u_k^2).
- runtime_s: wall time of the closed loop (estimation + forecast + planning + simulation),
  the paper's tic-toc; ROM fitting and data loading are reported separately.
- twr50: fraction of states x_1..x_K (after each applied step) within ``radius`` of the
  target, as in the Balloon Learning Environment's TWR50 (radius_km = 50 by default).
- mean_dist_km over x_1..x_K; solve_p50/p95/max_ms per planner call; solver_failures: steps
  whose plan failed and fell back; field_rmse_mps: mean over steps of the volume-weighted RMS
  of the estimated minus true horizontal wind; out_of_domain_frac: states outside the grid box;
  out_{west,east,south,north}_frac: states past that face (``romexp.sim.domain``).
- path_wind_rmse_mps (and path_wind_rmse_late_mps, field_rmse_late_mps over the last quarter
  of the steps): the same error at the agent only, ``romexp.metrics.estimation``.
- j_cl: the closed-loop cost actually incurred, the planners' normalised stage cost averaged
  over the loop (``closed_loop_cost``) with the run's planner weights w_p, w_u, L when it has
  them (``result.cost_weights``), else the defaults w_p = 1, w_u = 0.05, L = 100 km:
      J_cl = (1/K) sum_{k=0}^{K-1} [ w_p ||x_h,k+1 - x_ref||^2 / L^2 + w_u (u_k / u_max)^2 ],
  states after each applied step as for TWR50. It is what an MPC planner minimises, so it
  compares planner configurations (converged vs capped iterations, starts) on one scale.
- effort (energy-like; a real balloon vents or pumps air to move): ``climb_h`` / ``sink_h``,
  the time (h) spent climbing (u_k > tol) and sinking (u_k < -tol), with tol = 1 % of u_max,
  ``climb_frac`` / ``sink_frac`` the same as fractions of the K steps, and ``mean_abs_u_mps``,
  the mean |u_k| (``effort``).
"""

from __future__ import annotations

import numpy as np

from romexp.metrics.estimation import estimation_metrics

REQUIRED_KEYS = (
    "d_f_km",
    "gamma_bar",
    "u_rms_mps",
    "runtime_s",
    "twr50",
    "mean_dist_km",
    "solve_p50_ms",
    "solve_p95_ms",
    "solver_failures",
    "field_rmse_mps",
)


def distances(result) -> np.ndarray:
    """Horizontal distance to the target (m) of every state x_0..x_K."""
    return np.linalg.norm(result.x[:, :2] - result.target[None, :], axis=1)


def alignment(result) -> np.ndarray:
    """cos(xdot, v_pred) per step (NaN where undefined)."""
    xdot = np.array(result.v_true, float)
    vp = np.array(result.v_pred, float)
    if not getattr(result, "vertical_advection", False):  # w does not move the agent
        xdot[:, 2] = 0.0
        vp[:, 2] = 0.0
    xdot[:, 2] += result.u
    num = np.sum(xdot * vp, axis=1)
    den = np.linalg.norm(xdot, axis=1) * np.linalg.norm(vp, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 1e-12, num / np.where(den > 0, den, 1.0), np.nan)


def closed_loop_cost(result, w_p: float = 1.0, w_u: float = 0.05, length_scale_km: float = 100.0) -> float:
    """J_cl (module docstring): mean over the K steps of w_p ||x_h,k+1 - x_ref||^2 / L^2 + w_u (u_k/u_max)^2."""
    L = length_scale_km * 1e3
    d = distances(result)[1:] / L
    un = np.asarray(result.u, float) / float(result.u_max)
    return float(np.mean(w_p * d**2 + w_u * un**2))


def effort(result, tol_frac: float = 0.01) -> dict[str, float]:
    """Time climbing / sinking (h and fraction of the steps) and the mean |u| (module docstring)."""
    u = np.asarray(result.u, float)
    dt = np.diff(np.asarray(result.t, float))
    tol = tol_frac * float(result.u_max)
    up, down = u > tol, u < -tol
    n = max(u.size, 1)
    return {
        "climb_h": float(np.sum(dt[up]) / 3600.0),
        "sink_h": float(np.sum(dt[down]) / 3600.0),
        "climb_frac": float(np.count_nonzero(up) / n),
        "sink_frac": float(np.count_nonzero(down) / n),
        "mean_abs_u_mps": float(np.mean(np.abs(u))) if u.size else 0.0,
    }


def compute_metrics(result) -> dict[str, float]:
    d = distances(result)
    after = d[1:]
    cos = alignment(result)
    st = np.asarray(result.solve_time, float) * 1e3
    return {
        "d_f_km": float(d[-1] / 1e3),
        "gamma_bar": float(np.nanmean(cos)) if np.any(np.isfinite(cos)) else float("nan"),
        "u_rms_mps": float(np.sqrt(np.mean(np.square(result.u)))),
        "runtime_s": float(result.wall_time_s),
        "twr50": float(np.mean(after <= result.radius)),
        "mean_dist_km": float(np.mean(after) / 1e3),
        "min_dist_km": float(np.min(d) / 1e3),
        "solve_p50_ms": float(np.percentile(st, 50)),
        "solve_p95_ms": float(np.percentile(st, 95)),
        "solve_max_ms": float(np.max(st)),
        "solver_failures": int(np.count_nonzero(~np.asarray(result.success, bool))),
        "field_rmse_mps": float(np.mean(result.field_rmse)),
        "out_of_domain_frac": float(np.mean(~np.asarray(result.in_domain, bool))),
        **{f"out_{face}_frac": v for face, v in getattr(result, "out_of_domain", {}).items() if face != "outside"},
        "rom_blowups": int(result.rom_blowups),
        "n_steps": int(result.u.size),
        "j_cl": closed_loop_cost(result, **getattr(result, "cost_weights", {})),
        **estimation_metrics(result),
        **effort(result),
    }


SUMMARY_KEYS = REQUIRED_KEYS + (
    "path_wind_rmse_mps",
    "solve_max_ms",
    "min_dist_km",
    "out_of_domain_frac",
    "rom_blowups",
    "forecast_rmse_1h",
    "persistence_rmse_1h",
    "forecast_rmse_6h",
    "persistence_rmse_6h",
    "data_time_s",
    "fit_time_s",
    "jit_compile_s",
    "climb_h",
    "sink_h",
    "mean_abs_u_mps",
)


def format_table(metrics: dict[str, float], title: str = "romexp metrics", keys=SUMMARY_KEYS) -> str:
    """A two-column plain-text table of the summary metrics (all of them are in metrics.json)."""
    metrics = {k: metrics[k] for k in keys if k in metrics} if keys else metrics
    width = max(len(k) for k in metrics)
    lines = [title, "-" * (width + 16)]
    for k, v in metrics.items():
        val = f"{v:d}" if isinstance(v, (int, np.integer)) else f"{v:.4g}"
        lines.append(f"{k:<{width}}  {val:>12}")
    return "\n".join(lines)
