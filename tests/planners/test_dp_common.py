"""What both dynamic programs (``planner=dp``: ``DPPlanner``, backward; ``planner=dp_forward``:
``ForwardDPPlanner``) must do, one test parametrized over the planner class: the config and the
checks of the parameters they share, the analytic cases (a uniform wind: the drift, u = 0; two
layers: the one toward the target), the actuator's bounds and commands, the fallback."""

from __future__ import annotations

import inspect

import numpy as np
import pytest

from helpers.configs import planner_yaml
from helpers.two_layer import DT, U_MAX, Z_MAX, Z_MIN, C, N, basis_two_layer, ctx, rate_table
from romexp.data.grid import Grid
from romexp.interfaces import Planner
from romexp.planners.baselines import GreedyPlanner
from romexp.planners.costs import CostSettings, outside
from romexp.planners.dp import DPPlanner
from romexp.planners.dp_forward import ForwardDPPlanner
from romexp.rom.basis import ModalBasis
from romexp.sim.actuator import Symmetric

OPTION = {DPPlanner: "dp", ForwardDPPlanner: "dp_forward"}
OWN = {DPPlanner: {}, ForwardDPPlanner: {"stage_min": 20.0}}  # the forward DP: 2 steps per stage


@pytest.fixture(params=[DPPlanner, ForwardDPPlanner], ids=["dp", "dp_forward"])
def cls(request):
    return request.param


def make(cls, target_x=2e5, actuator=None, basis=None, n=N, **kw):
    p = cls(horizon_h=n * DT / 3600.0, **{**OWN[cls], **kw})
    p.setup(ctx(basis_two_layer() if basis is None else basis, target_x, actuator, n=n))
    return p


def test_the_option_builds_the_class_and_the_shared_checks(cls):
    from hydra.utils import instantiate
    from omegaconf import OmegaConf

    cfg = planner_yaml(OPTION[cls])
    p = instantiate(OmegaConf.create(cfg))
    assert type(p) is cls and isinstance(p, Planner) and p.cost == CostSettings(kind="quadratic")
    assert set(inspect.signature(cls.__init__).parameters) - {"self"} == set(cfg) - {"_target_"}
    for bad, match in (
        (dict(cost="l1"), r"cost must be one of quadratic, twr, got 'l1'"),
        (dict(n_commands=4), r"n_commands must be an odd integer >= 3, got 4"),
        (dict(n_alt=1), r"n_alt must be an integer >= 2, got 1"),
        (dict(cost={"w_u": -1.0}), r"w_u must be a finite number >= 0, got -1.0"),
        (dict(refine=0), r"refine must be an integer >= 1, got 0"),
        (dict(wind="oracle"), r"wind must be one of forecast, truth, got 'oracle'"),
    ):
        with pytest.raises(ValueError, match=match):
            cls(**bad)


def _uniform_basis(u=10.0, v=0.0) -> ModalBasis:
    # dt u = 6 km = the grid spacing: every arrival point is a node
    g = Grid(x=np.linspace(-48e3, 48e3, 17), y=np.linspace(-48e3, 48e3, 17), z=np.linspace(16e3, 30e3, 8))
    mean = np.stack([np.full(g.shape, u), np.full(g.shape, v)])
    modes = np.zeros((1, 2) + g.shape)
    return ModalBasis(g, ("u", "v"), np.ones(2), mean, modes, np.ones(1))


@pytest.mark.parametrize("cost", ["quadratic", "twr"])
def test_uniform_wind_path_is_the_analytic_drift(cls, cost):
    p = cls(horizon_h=N * DT / 3600.0, cost=cost, n_alt=41, **OWN[cls])  # levels 300 m = dt u_max / 2 apart
    p.setup(ctx(_uniform_basis(), target_x=30e3, z_min=17e3, z_max=29e3))
    x0 = np.array([-30e3, 6e3, 20e3])
    res = p.plan(x0, 0.0, C())
    i = np.arange(N + 1)
    np.testing.assert_allclose(res.x[:, 0], x0[0] + i * DT * 10.0, atol=1e-6)
    np.testing.assert_allclose(res.x[:, 1], x0[1], atol=1e-6)
    np.testing.assert_array_equal(res.u, 0.0)  # altitude changes buy nothing in a uniform wind
    np.testing.assert_allclose(res.x[:, 2], x0[2])
    # every point on a node: no interpolation error, the search's value is the cost exactly
    assert res.info["value"] == pytest.approx(res.cost, rel=1e-9, abs=1e-12)
    q = p.cost_.weights
    d = np.hypot(res.x[:, 0] - 30e3, res.x[:, 1])
    ell = (d / 1e5) ** 2 if cost == "quadratic" else outside(d, 5e4) + 0.1 * np.maximum(d - 5e4, 0) / 1e5
    assert res.cost == pytest.approx(q @ ell, rel=1e-12)


@pytest.mark.parametrize("cost", ["quadratic", "twr"])
@pytest.mark.parametrize("target_x, sign", [(2e5, +1), (-2e5, -1)])
def test_picks_the_layer_toward_the_target(cls, cost, target_x, sign):
    p = make(cls, target_x, cost=cost)
    x0 = np.array([0.0, 0.0, 21.5e3])  # just below the split: the eastward layer is above
    res = p.plan(x0, 0.0, C())
    assert res.success and res.u.shape == (N,) and res.x.shape == (N + 1, 3)
    assert sign * res.u[0] > 0 and sign * (res.x[-1, 2] - 22.5e3) > 1e3 and sign * res.x[-1, 0] > 1e4
    assert res.cost == pytest.approx(p.cost_.total(res.x, res.u), rel=1e-12)  # J of the returned path
    assert -sign * p.plan(x0, 0.0, C(-2.0)).u[0] > 0  # the forecast coefficient flips the layers


def test_plan_costs_less_than_hold_and_greedy(cls):
    """Deep in the wrong layer: the plan's J (same cost) is below both baselines' on the same model."""
    x0 = np.array([0.0, 0.0, 17.0e3])
    p = make(cls, 2e5)
    res = p.plan(x0, 0.0, C())
    g = GreedyPlanner(horizon_h=N * DT / 3600.0)
    g.setup(ctx(basis_two_layer(), 2e5))
    ug = g.plan(x0, 0.0, C()).u
    J = p.cost_.total
    assert res.cost < J(p.interpolant.rollout(x0, ug, C(), DT), ug)
    assert res.cost < J(p.interpolant.rollout(x0, 0 * ug, C(), DT), 0 * ug)


@pytest.mark.parametrize("discrete", [False, True])
def test_rate_table_bounds_respected_and_discrete_returns_commands(cls, tmp_path, discrete):
    act = rate_table(tmp_path, discrete)
    for target_x, z0 in ((2e5, 21.5e3), (-2e5, 23.5e3), (2e5, Z_MAX - 100.0), (-2e5, Z_MIN + 50.0)):
        p = make(cls, target_x, actuator=act)
        res = p.plan(np.array([0.0, 0.0, z0]), 0.0, C())
        z = res.x[:, 2]
        lo, hi = act.bounds(z[:-1])
        assert np.all(res.u >= lo - 1e-12) and np.all(res.u <= hi + 1e-12)
        assert np.all((z >= Z_MIN - 1e-9) & (z <= Z_MAX + 1e-9))
        np.testing.assert_allclose(z[1:], np.clip(z[:-1] + DT * res.u, Z_MIN, Z_MAX), atol=1e-6)
        if discrete:
            assert np.isclose(res.u[:, None], act.commands(z[:-1])).any(axis=1).all()
    res = make(cls, 2e5, actuator=act).plan(np.array([0.0, 0.0, 21.5e3]), 0.0, C())
    assert 0 < res.u[0] <= act.bounds(21.5e3)[1] + 1e-12 < U_MAX  # climbs toward the eastward layer, within the table


def test_discrete_symmetric_commands_and_fallback(cls):
    p = make(cls, 2e5, actuator=Symmetric(U_MAX, discrete=True))
    res = p.plan(np.array([0.0, 0.0, 21.5e3]), 0.0, C())
    assert set(np.unique(res.u)) <= {-U_MAX, 0.0, U_MAX} and res.u[0] == U_MAX
    bad = p.plan(np.array([0.0, 0.0, 21.5e3]), 0.0, np.full((N + 1, 1), np.nan))
    assert not bad.success and np.all(bad.u == 0.0)
