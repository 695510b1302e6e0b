"""The dynamic-programming planner (romexp.planners.dp) and the station costs (romexp.planners.costs)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import RegularGridInterpolator

from helpers.two_layer import DT, Z_MAX, Z_MIN, C, N, basis_two_layer, ctx, rate_table
from romexp.planners.costs import StationCost, outside
from romexp.planners.dp import DPPlanner, axis_lut, refined_axis
from romexp.sim.actuator import RateTable


def planner(target_x=2e5, actuator=None, **kw):
    p = DPPlanner(horizon_h=N * DT / 3600.0, **kw)
    p.setup(ctx(basis_two_layer(), target_x, actuator))
    return p


def test_own_parameter_checks():
    assert DPPlanner().horizon_h == 6.0  # planner/dp.yaml; the shared checks: test_dp_common.py
    with pytest.raises(ValueError, match=r"refine_radius_km must be a finite number > 0, got 0.0"):
        DPPlanner(refine_radius_km=0.0)


def test_the_path_is_the_euler_model_of_the_planners_spline_wind():
    """(The layer it picks and the other shared cases: test_dp_common.py.)"""
    p = planner(2e5)
    x0 = np.array([0.0, 0.0, 21.5e3])
    res = p.plan(x0, 0.0, C())
    np.testing.assert_allclose(res.x, p.interpolant.rollout(x0, res.u, C(), DT), atol=1e-6)


@pytest.mark.parametrize("cost", ["quadratic", "twr"])
def test_value_at_x0_is_the_plan_cost_within_interpolation_error(cost):
    x0 = np.array([0.0, 0.0, 21.5e3])
    errs = []
    for refine, n_alt in ((1, 14), (4, 27)):
        p = planner(2e5, cost=cost, refine=refine, refine_radius_km=1e3, n_alt=n_alt)
        res = p.plan(x0, 0.0, C())
        assert res.cost == pytest.approx(p.cost_.total(res.x, res.u), rel=1e-12)  # J of the returned path
        errs.append(abs(res.info["value"] - res.cost) / res.cost)
    assert errs[1] < 0.02 and errs[1] < 0.5 * errs[0]  # and it shrinks with the grid spacing


def test_backward_pass_matches_a_scipy_reference():
    """The compiled recursion against a plain NumPy/SciPy one (RegularGridInterpolator, clamped)."""
    rng = np.random.default_rng(3)
    basis = basis_two_layer()
    basis.modes = rng.normal(size=(2,) + basis.mean.shape) * 3.0
    p = DPPlanner(horizon_h=3 * DT / 3600.0, n_alt=9, refine=2, refine_radius_km=150.0)
    n = 3
    p.setup(ctx(basis, 1e5, n=n))
    coeffs = rng.normal(size=(n + 1, 2))
    V = p.values(coeffs).copy()
    Z, Y, X = np.meshgrid(p.zs_, p.ys_, p.xs_, indexing="ij")
    nodes = np.stack([X, Y, Z], axis=-1).reshape(-1, 3)
    lo, hi = nodes.min(axis=0), nodes.max(axis=0)
    ref = np.empty_like(V)
    ref[n] = p.q_[n] * p.cost_.position(nodes).reshape(V.shape[1:])
    cmds = p.actuator.commands(Z.reshape(-1), p.n_commands)
    for i in range(n - 1, -1, -1):
        f = RegularGridInterpolator((p.zs_, p.ys_, p.xs_), ref[i + 1])
        w = p.interpolant(nodes, coeffs[i])
        best = np.full(nodes.shape[0], np.inf)
        for c in range(cmds.shape[1]):
            zn = np.clip(nodes[:, 2] + DT * cmds[:, c], Z_MIN, Z_MAX)
            arr = np.clip(np.column_stack([nodes[:, :2] + DT * w, zn]), lo, hi)
            applied = (zn - nodes[:, 2]) / DT  # a move cut at the band costs what it moves
            best = np.minimum(best, p.cost_.effort(applied) + f(arr[:, ::-1]))
        ref[i] = (p.q_[i] * p.cost_.position(nodes) + best).reshape(V.shape[1:])
    np.testing.assert_allclose(V, ref, rtol=1e-9, atol=1e-12)


def test_climbs_at_the_rate_tables_full_rate(tmp_path):
    act = rate_table(tmp_path, False)
    res = planner(2e5, actuator=act).plan(np.array([0.0, 0.0, 21.5e3]), 0.0, C())
    assert res.u[0] == pytest.approx(act.bounds(21.5e3)[1])  # toward the eastward layer at the table's rate


def test_costs_by_hand():
    c = StationCost("twr", n_steps=4, target=np.zeros(2), radius=50e3, u_max=2.0, w_u=0.4, w_terminal=1.0, w_shape=0.0)
    np.testing.assert_allclose(c.weights, [0, 0.25, 0.25, 0.25, 1.25])
    x = np.array([[70e3, 0], [60e3, 0], [40e3, 0], [55e3, 0], [10e3, 0]])
    assert c.total(x, np.array([2.0, 0, 0, -1.0])) == pytest.approx(0.25 * 2 + 0.1 * (1 + 0.25))
    q = StationCost("quadratic", n_steps=4, target=np.zeros(2), radius=50e3, u_max=1.0)
    np.testing.assert_allclose(q.weights, [0.25, 0.25, 0.25, 0.25, 2.0])
    assert q.position(np.array([30e3, 40e3])) == pytest.approx(0.25)
    d = np.array([40e3, 50e3, 60e3])
    np.testing.assert_array_equal(outside(d, 50e3), [0, 0, 1])
    np.testing.assert_allclose(outside(d, 50e3, smooth=5e3), 1 / (1 + np.exp(-(d - 50e3) / 5e3)))


def test_grid_helpers():
    ax = refined_axis(np.linspace(0, 10, 11), centre=5.0, half_width=1.0, factor=4)
    np.testing.assert_allclose(ax, np.r_[0:4.0:1.0, np.linspace(4, 6, 9), 7:11.0:1.0])
    lut, inv = axis_lut(ax)
    from romexp.planners.dp import _locate

    for q in np.r_[-1.0, ax, np.random.default_rng(0).uniform(-1, 11, 200), 12.0]:
        i, t = _locate(ax, lut, inv, q)
        qc = min(max(q, 0.0), 10.0)
        assert 0 <= i <= ax.size - 2 and -1e-12 <= t <= 1 + 1e-12
        assert ax[i] + t * (ax[i + 1] - ax[i]) == pytest.approx(qc, abs=1e-12)


# ------------------------------------------------------------------ end to end (romexp command)
from helpers.cli import FAST, run_romexp, tiny_cache  # noqa: E402,F401

BALLOON = ["scenario.alt_min_km=15", "scenario.alt_max_km=19.5", "scenario.start_alt_km=17"]


@pytest.mark.cli
def test_romexp_planner_dp_end_to_end(tmp_path, tiny_cache):
    import json

    import xarray as xr

    r = run_romexp([*FAST, "tracking=none", "planner=dp"], tmp_path / "default", tiny_cache, tracked=False)
    assert r.returncode == 0, r.stderr[-3000:]
    m = json.loads((tmp_path / "default" / "run" / "metrics.json").read_text())
    assert m["n_steps"] == 6 and m["solver_failures"] == 0 and {"climb_h", "sink_h", "mean_abs_u_mps"} <= set(m)
    # the realistic actuator: the shipped rate table, discrete commands, a band inside the table
    args = [*FAST, "tracking=none", "planner=dp", "scenario/actuator=rate_table_discrete", *BALLOON]
    r = run_romexp(args, tmp_path / "rates", tiny_cache, tracked=False)
    assert r.returncode == 0, r.stderr[-3000:]
    tr = xr.open_dataset(tmp_path / "rates" / "run" / "trajectory.nc")
    u, z = tr["u_z"].values, tr["z"].values[:-1]
    act = RateTable("romexp/data/actuator_rates.csv", discrete=True)
    assert np.isclose(u[:, None], act.commands(z)).any(axis=1).all()
    assert np.all((tr["z"].values >= 15e3 - 1e-6) & (tr["z"].values <= 19.5e3 + 1e-6))


def test_uncovered_band_fails_before_any_data(tmp_path):
    from hydra import compose, initialize_config_dir

    from romexp.app import CONF_DIR
    from romexp.experiment import ConfigError, build

    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        cfg = compose(
            "config",
            overrides=[
                "planner=dp",
                "scenario/actuator=rate_table",
                "scenario.alt_min_km=15",
                "scenario.alt_max_km=25",
                f"data.cache_dir={tmp_path}",
                "tracking=none",
            ],
        )
    with pytest.raises(ConfigError, match=r"covers altitudes \[14.89, 19.69\] km, not .* band \[15, 25\] km"):
        build(cfg)
