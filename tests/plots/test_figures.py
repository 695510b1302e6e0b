"""Figures: each function writes a non-empty PNG and draws what it claims (labels, units, data)."""

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pandas as pd
import pytest

from helpers.models import ScriptedPlanner, dataset_from_basis, rotating_rom, small_grid, smooth_orthonormal_basis
from romexp.data.contract import FlowData
from romexp.estimators import EKFEstimator
from romexp.metrics.forecast_skill import forecast_skill
from romexp.plots import (
    FIGURE_FILES,
    figures_for_run,
    plot_energy_spectrum,
    plot_field_rmse,
    plot_field_slices,
    plot_forecast_skill,
    plot_performance,
    plot_sweep,
    plot_trajectory_3d,
    wind_direction_deg,
    wind_profile_along,
)
from romexp.plots.run import snapshot_step
from romexp.sim import Scenario, run_closed_loop
from romexp.sim.truth import TrueWind

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _is_png(path) -> bool:
    with open(path, "rb") as f:
        head = f.read(8)
    return head == PNG_MAGIC and path.stat().st_size > 1000


def _panels(fig):
    return [a for a in fig.axes if a.get_label() != "<colorbar>"]


def _colorbars(fig):
    return [a for a in fig.axes if a.get_label() == "<colorbar>"]


@pytest.fixture(autouse=True)
def _fast_dpi(request, monkeypatch):
    """Content, not resolution, is under test: render at 72 dpi except where a test says so."""
    import romexp.plots.style as style

    if "full_dpi" not in request.fixturenames:
        monkeypatch.setattr(style, "DPI", 72)


@pytest.fixture
def full_dpi():
    """Request this to render at the library's own DPI."""


def _png_size(path) -> tuple[int, int]:
    with open(path, "rb") as f:
        head = f.read(24)
    return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")


@pytest.fixture(scope="module")
def run():
    """A tiny closed loop exactly as in tests/sim/test_loop.py (EKF, scripted planner)."""
    basis = smooth_orthonormal_basis(small_grid(), r=6)
    model = rotating_rom(basis)
    a = model.forecast(np.sqrt(basis.energies), 3600.0, 5)
    ds = dataset_from_basis(basis, a)
    sc = Scenario(duration_h=2.0, dt_min=10.0, start_km=(0.0, 0.0), start_alt_km=20.0, n_sensors=3)
    res = run_closed_loop(FlowData(ds, ds), model, EKFEstimator(), ScriptedPlanner(u=0.2), sc)
    return {"basis": basis, "model": model, "ds": ds, "res": res, "truth": TrueWind(ds, basis.components)}


def test_field_slices_plot_u2_plus_v2_of_prediction_and_truth(run, tmp_path):
    basis, res = run["basis"], run["res"]
    rng = np.random.default_rng(3)
    true_field = basis.reconstruct(res.a_hat[4]) + rng.normal(0, 2.0, basis.mean.shape)
    levels = [1, 3, 5]
    path, fig = plot_field_slices(
        basis, res.a_hat[4], true_field, 0.67, tmp_path / "f.png", levels=levels, return_fig=True
    )
    assert _is_png(path)
    panels = _panels(fig)
    assert len(panels) == 2 * len(levels)
    (cb,) = _colorbars(fig)
    assert "u^2 + v^2" in cb.get_ylabel() and "m$^{2}$ s$^{-2}$" in cb.get_ylabel()
    assert all("km" in a.get_xlabel() for a in panels[3:]) and "km" in panels[0].get_ylabel()
    assert panels[0].get_ylabel().startswith("Predicted") and panels[3].get_ylabel().startswith("Actual")
    assert panels[1].get_title() == f"$z$ = {basis.grid.z[3] / 1e3:.1f} km"
    pred = basis.reconstruct(res.a_hat[4])
    iz, iy, ix = 3, 2, 6
    shown_pred = np.asarray(panels[1].collections[0].get_array()).reshape(basis.grid.shape[1:])
    shown_true = np.asarray(panels[4].collections[0].get_array()).reshape(basis.grid.shape[1:])
    assert shown_true[iy, ix] == pytest.approx(true_field[0, iz, iy, ix] ** 2 + true_field[1, iz, iy, ix] ** 2)
    assert shown_pred[iy, ix] == pytest.approx(pred[0, iz, iy, ix] ** 2 + pred[1, iz, iy, ix] ** 2)
    # one shared colour scale
    clims = {a.collections[0].get_clim() for a in panels}
    assert len(clims) == 1


def test_field_rmse_in_hours_with_overlays(run, tmp_path):
    res = run["res"]
    path, fig = plot_field_rmse(
        res.t, res.field_rmse, tmp_path / "r.png", others={"Open loop": 2 * res.field_rmse}, return_fig=True
    )
    assert _is_png(path)
    (ax,) = _panels(fig)
    assert ax.get_xlabel() == "Time (h)" and "m s$^{-1}$" in ax.get_ylabel()
    lines = ax.get_lines()
    assert len(lines) == 2
    np.testing.assert_allclose(lines[0].get_xdata(), res.t[: res.field_rmse.size] / 3600.0)
    np.testing.assert_allclose(lines[1].get_ydata(), 2 * res.field_rmse)
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["Estimate", "Open loop"]


def test_trajectory_3d_draws_path_box_cylinder_target(run, tmp_path):
    res, grid = run["res"], run["basis"].grid
    path, fig = plot_trajectory_3d(
        res.x, res.target, res.radius, grid, tmp_path / "t.png", title="T = 1 h", return_fig=True
    )
    assert _is_png(path)
    (ax,) = _panels(fig)
    assert ax.name == "3d"
    assert "km" in ax.get_xlabel() and "km" in ax.get_ylabel() and ax.get_zlabel() == "Altitude (km)"
    path_lines = [ln for ln in ax.get_lines() if len(ln.get_xdata()) == res.x.shape[0]]
    xs, ys, zs = path_lines[-1].get_data_3d()
    np.testing.assert_allclose(np.column_stack([xs, ys, zs]), res.x / 1e3)
    assert ax.get_xlim()[0] <= grid.x[0] / 1e3 and ax.get_xlim()[1] >= grid.x[-1] / 1e3
    assert ax.get_zlim()[0] <= grid.z[0] / 1e3 and ax.get_zlim()[1] >= grid.z[-1] / 1e3
    target = [ln for ln in ax.get_lines() if ln.get_linestyle() == "--"]
    assert len(target) == 1 and np.allclose(target[0].get_data_3d()[0], res.target[0] / 1e3)
    assert len(ax.collections) >= 1  # the translucent cylinder (and markers)
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert {"Path", "Start", "End", "Target", "Domain"} <= set(labels)


def test_wind_direction_convention_toward_clockwise_from_north():
    np.testing.assert_allclose(wind_direction_deg([1, 0, 0, -1, 1], [0, 1, -1, 0, 1]), [90, 0, 180, 270, 45])


def test_performance_panels_and_eastward_background(run, tmp_path):
    basis, res = run["basis"], run["res"]
    # pure eastward truth: u = 7 m/s, v = 0 everywhere
    east = smooth_orthonormal_basis(basis.grid, r=2)
    east.mean[0], east.mean[1] = 7.0, 0.0
    ds = dataset_from_basis(east, np.zeros((3, 2)))
    prof = wind_profile_along(TrueWind(ds, east.components), res.x, res.t)
    assert prof["u"].shape == (res.t.size, basis.grid.z.size)
    np.testing.assert_allclose(prof["u"], 7.0)
    np.testing.assert_allclose(prof["v"], 0.0, atol=1e-12)
    path, fig = plot_performance(
        res.t, res.x, res.u, res.target, prof, tmp_path / "p.png", radius=res.radius, u_max=res.u_max, return_fig=True
    )
    assert _is_png(path)
    panels = _panels(fig)
    assert [a.get_ylabel() for a in panels] == ["Altitude (km)", "$u_z$ (m s$^{-1}$)", "Distance (km)"]
    assert panels[-1].get_xlabel() == "Time (h)"
    (cb,) = _colorbars(fig)
    label = cb.get_xlabel()
    assert "toward" in label and "clockwise from N" in label and "°" in label
    assert cb.get_xlim() == (0.0, 360.0)
    background = panels[0].collections[0]
    assert background.get_cmap().name == "twilight"
    np.testing.assert_allclose(np.asarray(background.get_array()), 90.0)
    # altitude and distance are the run's, in km
    alt = panels[0].get_lines()[0]
    np.testing.assert_allclose(alt.get_ydata(), res.x[:, 2] / 1e3)
    dist = panels[2].get_lines()[0]
    np.testing.assert_allclose(dist.get_ydata(), np.hypot(*(res.x[:, :2] - res.target).T) / 1e3)
    assert any(np.allclose(ln.get_ydata(), res.radius / 1e3) for ln in panels[2].get_lines()[1:])


def test_energy_spectrum_marks_kept_modes(run, tmp_path):
    basis = run["basis"]
    path, fig = plot_energy_spectrum(basis, tmp_path / "e.png", return_fig=True)
    assert _is_png(path)
    ax_e, ax_c = _panels(fig)
    assert "m$^{2}$ s$^{-2}$" in ax_e.get_ylabel() and ax_e.get_yscale() == "log"
    assert ax_c.get_ylabel() == "Cumulative energy (%)"
    kept = next(ln for ln in ax_e.get_lines() if ln.get_label() == "Kept")
    np.testing.assert_allclose(kept.get_ydata(), basis.energies)
    cum = np.concatenate([ln.get_ydata() for ln in ax_c.get_lines()[:1]])
    assert cum[-1] == pytest.approx(100.0)
    assert any(f"$r$ = {basis.n_modes}" in t.get_text() for t in ax_c.texts)
    # plain arrays too, and a long spectrum on a log axis
    p2 = plot_energy_spectrum(np.exp(-np.arange(200) / 10.0), tmp_path / "e2.png", n_kept=20)
    assert _is_png(p2)


def test_forecast_skill_lines_and_dashed_persistence(run, tmp_path):
    df = forecast_skill(run["model"], run["ds"], max_lead_h=2.0, n_starts=2)
    path, fig = plot_forecast_skill(
        {"Galerkin": df, "Scaled": df.assign(model_rmse_mps=0.5 * df.model_rmse_mps)},
        tmp_path / "s.png",
        return_fig=True,
    )
    assert _is_png(path)
    (ax,) = _panels(fig)
    assert ax.get_xlabel() == "Lead time (h)" and "m s$^{-1}$" in ax.get_ylabel()
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    assert set(lines) == {"Galerkin", "Scaled", "Persistence"}
    assert lines["Persistence"].get_linestyle() == "--"
    np.testing.assert_allclose(lines["Persistence"].get_ydata(), df.persistence_rmse_mps)
    np.testing.assert_allclose(lines["Galerkin"].get_xdata(), df.lead_h)


def test_sweep_mean_and_sem_over_seeds(tmp_path):
    rows = [
        dict(horizon_h=h, seed=s, d_f_km=h + s, twr50=0.1 * s, u_rms_mps=0.5, runtime_s=10 * h)
        for h in (1.5, 3.0, 6.0)
        for s in (0, 1, 2)
    ]
    df = pd.DataFrame(rows)
    path, fig = plot_sweep(df, path=tmp_path / "w.png", return_fig=True)
    assert _is_png(path)
    panels = [a for a in _panels(fig) if a.get_visible()]
    assert len(panels) == 4
    assert [a.get_ylabel() for a in panels] == [
        "$d_f$ (km)",
        "TWR50 (fraction)",
        r"$u_\mathrm{rms}$ (m s$^{-1}$)",
        "Runtime (s)",
    ]
    assert panels[-1].get_xlabel() == "Prediction horizon (h)"
    line = panels[0].get_lines()[0]
    np.testing.assert_allclose(line.get_ydata(), [2.5, 4.0, 7.0])  # mean over seeds 0, 1, 2
    assert line.get_linestyle() == "-"  # a numeric x is a trend: the means are joined
    # error bars span +- SEM = std (ddof 1) / sqrt(3) = 1 / sqrt(3)
    seg = panels[0].collections[0].get_segments()
    np.testing.assert_allclose([s[1, 1] - s[0, 1] for s in seg], 2.0 / np.sqrt(3))
    assert fig._suptitle.get_text() == "mean ± SEM over 3 runs"
    _, fig2 = plot_sweep(
        df.assign(est=np.where(df.seed == 0, "A", "B")),
        hue="est",
        metrics=("d_f_km",),
        path=tmp_path / "w2.png",
        return_fig=True,
    )
    assert len(_panels(fig2)[0].containers) == 2 and fig2.legends


@pytest.mark.slow
def test_figures_for_run_writes_all_with_fixed_names(run, tmp_path):
    res = run["res"]
    skill = pd.DataFrame(
        {"lead_h": [0.0, 1.0, 2.0], "model_rmse_mps": [0.1, 0.3, 0.5], "persistence_rmse_mps": [0.1, 0.6, 1.0]}
    )
    paths = figures_for_run(res, run["basis"], run["truth"], tmp_path / "figs", skill_df=skill, hour=15)
    assert [p.name for p in paths] == list(FIGURE_FILES.values())
    assert all(_is_png(p) for p in paths)
    paths = figures_for_run(res, run["basis"], run["truth"], tmp_path / "figs2")
    assert len(paths) == 5 and "fig_forecast_skill.png" not in {p.name for p in paths}
    K = res.a_hat.shape[0]
    assert snapshot_step(res, 15) == K - 1  # hour 15 of a 2-h run clamps to its last step
    assert snapshot_step(res, None) == 6  # the middle: 1 h at 10-min steps
    assert snapshot_step(res, -3) == 0


def test_column_width_at_200_dpi(run, tmp_path, full_dpi):
    res = run["res"]
    path = plot_field_rmse(res.t, res.field_rmse, tmp_path / "r.png")
    w, h = _png_size(path)
    assert 600 <= w <= 760 and h < w  # ~3.5 in at 200 dpi (tight box)


def test_figures_for_run_without_pod_energy_skips_only_that_figure(run, tmp_path):
    """A basis with no energy (a forecast-only flow model, flow_model=forecast) gets every figure
    but the POD energy spectrum, which has nothing to show (it used to fail the run at its end)."""
    import dataclasses

    basis = dataclasses.replace(run["basis"], energies=np.zeros(run["basis"].n_modes), spectrum=None)
    paths = figures_for_run(run["res"], basis, run["truth"], tmp_path / "figs")
    names = [p.name for p in paths]
    assert names == [n for k, n in FIGURE_FILES.items() if k not in ("pod_energy", "forecast_skill")]
    assert all(_is_png(p) for p in paths)
