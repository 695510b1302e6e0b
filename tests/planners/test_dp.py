"""The dynamic-programming planner (romexp.planners.dp) and the station costs (romexp.planners.costs)."""

from __future__ import annotations

import inspect

import numpy as np
import pytest
from scipy.interpolate import RegularGridInterpolator

from helpers.configs import planner_yaml
from helpers.two_layer import DT, U_MAX, Z_MAX, Z_MIN, C, N, basis_two_layer, ctx, rate_table
from romexp.data.grid import Grid
from romexp.interfaces import Planner
from romexp.planners.costs import CostSettings, StationCost, outside
from romexp.planners.dp import DPPlanner, axis_lut, refined_axis
from romexp.rom.basis import ModalBasis
from romexp.sim.actuator import RateTable, Symmetric


def planner(target_x=2e5, actuator=None, **kw):
    p = DPPlanner(horizon_h=N * DT / 3600.0, **kw)
    p.setup(ctx(basis_two_layer(), target_x, actuator))
    return p


def test_protocol_and_config():
    from hydra.utils import instantiate
    from omegaconf import OmegaConf

    cfg = planner_yaml("dp")
    p = instantiate(OmegaConf.create(cfg))
    assert isinstance(p, Planner) and p.horizon_h == 6.0 and p.cost == CostSettings(kind="quadratic")
    assert set(inspect.signature(DPPlanner.__init__).parameters) - {"self"} == set(cfg) - {"_target_"}
    for bad, match in (
        (dict(cost="l1"), r"cost must be one of quadratic, twr, got 'l1'"),
        (dict(n_commands=4), r"n_commands must be an odd integer >= 3, got 4"),
        (dict(n_alt=1), r"n_alt must be an integer >= 2, got 1"),
        (dict(cost={"w_u": -1.0}), r"w_u must be a finite number >= 0, got -1.0"),
        (dict(refine=0), r"refine must be an integer >= 1, got 0"),
        (dict(refine_radius_km=0.0), r"refine_radius_km must be a finite number > 0, got 0.0"),
    ):
        with pytest.raises(ValueError, match=match):
            DPPlanner(**bad)


@pytest.mark.parametrize("cost", ["quadratic", "twr"])
@pytest.mark.parametrize("target_x, sign", [(2e5, +1), (-2e5, -1)])
def test_dp_picks_the_layer_toward_the_target(cost, target_x, sign):
    p = planner(target_x, cost=cost)
    x0 = np.array([0.0, 0.0, 21.5e3])  # just below the split: the eastward layer is above
    res = p.plan(x0, 0.0, C())
    assert res.success and res.u.shape == (N,) and res.x.shape == (N + 1, 3)
    assert sign * res.u[0] > 0 and sign * (res.x[-1, 2] - 22.5e3) > 1e3 and sign * res.x[-1, 0] > 1e4
    # the path is the Euler model under the returned inputs (the planners' spline wind)
    np.testing.assert_allclose(res.x, p.interpolant.rollout(x0, res.u, C(), DT), atol=1e-6)
    # the forecast coefficient flips the layers: the other way
    assert -sign * p.plan(x0, 0.0, C(-2.0)).u[0] > 0


def test_dp_plan_costs_less_than_hold_and_greedy():
    """Deep in the wrong layer: the DP plan's J (same cost, same model) is below both baselines'."""
    from romexp.planners.baselines import GreedyPlanner

    x0 = np.array([0.0, 0.0, 17.0e3])
    p = planner(2e5)
    res = p.plan(x0, 0.0, C())
    g = GreedyPlanner(horizon_h=N * DT / 3600.0)
    g.setup(ctx(basis_two_layer(), 2e5))
    ug = g.plan(x0, 0.0, C()).u
    J = p.cost_.total
    assert res.cost < J(p.interpolant.rollout(x0, ug, C(), DT), ug) and res.cost < J(
        p.interpolant.rollout(x0, 0 * ug, C(), DT), 0 * ug
    )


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


def _uniform_basis(u=10.0, v=0.0) -> ModalBasis:
    # dt u = 6 km = the grid spacing: every arrival point is a node
    g = Grid(x=np.linspace(-48e3, 48e3, 17), y=np.linspace(-48e3, 48e3, 17), z=np.linspace(16e3, 30e3, 8))
    mean = np.stack([np.full(g.shape, u), np.full(g.shape, v)])
    modes = np.zeros((1, 2) + g.shape)
    return ModalBasis(g, ("u", "v"), np.ones(2), mean, modes, np.ones(1))


@pytest.mark.parametrize("cost", ["quadratic", "twr"])
def test_uniform_wind_path_is_the_analytic_drift(cost):
    p = DPPlanner(horizon_h=N * DT / 3600.0, cost=cost, n_alt=41)  # levels 300 m = dt u_max / 2 apart
    p.setup(ctx(_uniform_basis(), target_x=30e3, z_min=17e3, z_max=29e3))
    x0 = np.array([-30e3, 6e3, 20e3])
    res = p.plan(x0, 0.0, C())
    i = np.arange(N + 1)
    np.testing.assert_allclose(res.x[:, 0], x0[0] + i * DT * 10.0, atol=1e-6)
    np.testing.assert_allclose(res.x[:, 1], x0[1], atol=1e-6)
    np.testing.assert_array_equal(res.u, 0.0)  # altitude changes buy nothing in a uniform wind
    np.testing.assert_allclose(res.x[:, 2], x0[2])
    # every point on a node: no interpolation error, the value is the cost exactly
    assert res.info["value"] == pytest.approx(res.cost, rel=1e-9, abs=1e-12)
    q = p.cost_.weights
    d = np.hypot(res.x[:, 0] - 30e3, res.x[:, 1])
    ell = (d / 1e5) ** 2 if cost == "quadratic" else outside(d, 5e4) + 0.1 * np.maximum(d - 5e4, 0) / 1e5
    assert res.cost == pytest.approx(q @ ell, rel=1e-12)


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


@pytest.mark.parametrize("discrete", [False, True])
def test_rate_table_bounds_respected_and_discrete_returns_commands(tmp_path, discrete):
    act = rate_table(tmp_path, discrete)
    for target_x, z0 in ((2e5, 21.5e3), (-2e5, 23.5e3), (2e5, Z_MAX - 100.0), (-2e5, Z_MIN + 50.0)):
        p = planner(target_x, actuator=act)
        res = p.plan(np.array([0.0, 0.0, z0]), 0.0, C())
        z = res.x[:, 2]
        lo, hi = act.bounds(z[:-1])
        assert np.all(res.u >= lo - 1e-12) and np.all(res.u <= hi + 1e-12)
        assert np.all((z >= Z_MIN - 1e-9) & (z <= Z_MAX + 1e-9))
        np.testing.assert_allclose(z[1:], np.clip(z[:-1] + DT * res.u, Z_MIN, Z_MAX), atol=1e-9)
        if discrete:
            assert np.isclose(res.u[:, None], act.commands(z[:-1])).any(axis=1).all()
    p = planner(2e5, actuator=act)
    res = p.plan(np.array([0.0, 0.0, 21.5e3]), 0.0, C())
    assert res.u[0] == pytest.approx(act.bounds(21.5e3)[1])  # climbs toward the eastward layer at the table's rate
    assert res.u[0] < U_MAX


def test_discrete_symmetric_commands_and_fallback():
    p = planner(2e5, actuator=Symmetric(U_MAX, discrete=True))
    res = p.plan(np.array([0.0, 0.0, 21.5e3]), 0.0, C())
    assert set(np.unique(res.u)) <= {-U_MAX, 0.0, U_MAX} and res.u[0] == U_MAX
    bad = p.plan(np.array([0.0, 0.0, 21.5e3]), 0.0, np.full((N + 1, 1), np.nan))
    assert not bad.success and np.all(bad.u == 0.0)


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
