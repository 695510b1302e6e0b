"""All per-run figures of one closed loop, with fixed file names."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from romexp.conventions import HOUR
from romexp.plots.figures import (
    plot_energy_spectrum,
    plot_field_rmse,
    plot_field_slices,
    plot_forecast_skill,
    plot_performance,
    plot_trajectory_3d,
    wind_profile_along,
)

FIGURE_FILES = {
    "fields": "fig_fields_pred_vs_true.png",
    "field_rmse": "fig_field_rmse.png",
    "trajectory": "fig_trajectory_3d.png",
    "performance": "fig_performance.png",
    "pod_energy": "fig_pod_energy.png",
    "forecast_skill": "fig_forecast_skill.png",
}


def snapshot_step(result, hour: float | None) -> int:
    """Index k of the sampling step nearest ``hour`` (default: the middle of the run), clamped to the run."""
    t_all = np.asarray(result.t, float)
    t = t_all[: len(result.a_hat)]
    if hour is None:
        hour = 0.5 * (t_all[0] + t_all[-1]) / HOUR
    target = min(max(float(hour) * HOUR, t[0]), t[-1])
    return int(np.argmin(np.abs(t - target)))


def has_energy(basis) -> bool:
    """Whether ``basis`` (a ``ModalBasis``) has a mode with positive energy (its POD figure's content)."""
    lam = basis.spectrum if basis.spectrum is not None else basis.energies
    return bool(np.clip(np.asarray(lam, float), 0.0, None).sum() > 0)


def figures_for_run(result, basis, truth, out_dir, skill_df=None, hour=None) -> list[Path]:
    """Write the per-run figures of a ``ClosedLoopResult`` into ``out_dir``; return their paths.

    Fields (predicted = ubar + Phi a_hat_k vs the truth at the step nearest ``hour``, default the
    middle of the run, clamped to its length), field RMSE over time (with the POD projection of
    the truth as the floor any estimator on this basis can reach), 3-D trajectory, performance
    (wind direction at the agent's horizontal position as background), POD energy (when the basis
    has any: not for a forecast-only flow model), and forecast skill when ``skill_df`` is given.
    ``truth`` is the run's ``TrueWind``.
    """
    from romexp.sim.backends import horizontal_rmse

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []
    k = snapshot_step(result, hour)
    t_k = float(result.t[k])
    paths.append(plot_field_slices(basis, result.a_hat[k], truth.field(t_k), t_k / HOUR, out / FIGURE_FILES["fields"]))
    n = len(result.field_rmse)
    floor = np.array([horizontal_rmse(basis, result.a_true[i], truth.field(float(result.t[i]))) for i in range(n)])
    paths.append(
        plot_field_rmse(
            result.t[:n],
            result.field_rmse,
            out / FIGURE_FILES["field_rmse"],
            others={"Projection of truth (POD floor)": floor},
        )
    )
    paths.append(
        plot_trajectory_3d(result.x, result.target, result.radius, basis.grid, out / FIGURE_FILES["trajectory"])
    )
    profile = wind_profile_along(truth, result.x, result.t)
    paths.append(
        plot_performance(
            result.t,
            result.x,
            result.u,
            result.target,
            profile,
            out / FIGURE_FILES["performance"],
            radius=result.radius,
            u_max=getattr(result, "u_max", None),
        )
    )
    if has_energy(basis):  # a forecast-only flow model (flow_model=forecast) has no POD energy to plot
        paths.append(plot_energy_spectrum(basis, out / FIGURE_FILES["pod_energy"]))
    if skill_df is not None:
        paths.append(plot_forecast_skill(skill_df, out / FIGURE_FILES["forecast_skill"]))
    return paths
