"""Hold and greedy baselines (romexp.planners.baselines)."""

from __future__ import annotations

import numpy as np
import pytest

from helpers.two_layer import DT, U_MAX, Z_MAX, Z_MIN, N, basis_two_layer
from romexp.interfaces import Planner, PlanningContext
from romexp.planners.baselines import GreedyPlanner, HoldPlanner


def setup(cls, target_x=2e5, **kw):
    p = cls(horizon_h=N * DT / 3600.0, **kw)
    p.setup(
        PlanningContext(
            basis=basis_two_layer(),
            dt=DT,
            n_steps=N,
            target=np.array([target_x, 0.0]),
            z_min=Z_MIN,
            z_max=Z_MAX,
            u_max=U_MAX,
            radius=5e4,
        )
    )
    return p


def C(a=0.0):
    return np.full((N + 1, 1), a)


def euler(p, x0, u, coeffs):
    x = [np.asarray(x0, float)]
    for i in range(u.size):
        v = p.interpolant(x[-1][None], coeffs[i])[0]
        x.append(x[-1] + DT * np.array([v[0], v[1], u[i]]))
    return np.array(x)


def test_protocol():
    assert isinstance(HoldPlanner(), Planner) and isinstance(GreedyPlanner(), Planner)
    assert HoldPlanner().horizon_h == 6.0


def test_hold_returns_zeros_and_the_euler_path():
    p = setup(HoldPlanner)
    x0 = np.array([1e4, 2e4, 24e3])
    res = p.plan(x0, 0.0, C())
    assert res.success and res.u.shape == (N,) and np.all(res.u == 0.0)
    assert res.x.shape == (N + 1, 3) and np.all(res.x[:, 2] == 24e3)
    np.testing.assert_allclose(res.x, euler(p, x0, res.u, C()), atol=1e-6)
    assert res.x[-1, 0] > x0[0]  # eastward layer carries it east


@pytest.mark.parametrize("target_x, sign", [(2e5, +1), (-2e5, -1)])
def test_greedy_picks_the_layer_toward_the_target(target_x, sign):
    p = setup(GreedyPlanner, target_x=target_x)
    x0 = np.array([0.0, 0.0, 21.5e3])
    res = p.plan(x0, 0.0, C())
    assert res.success
    assert sign * res.u[0] == pytest.approx(U_MAX)  # full rate toward the better layer
    assert sign * (res.x[-1, 2] - 22.5e3) > 1e3 and sign * res.x[-1, 0] > 1e4
    assert np.all(np.abs(res.u) <= U_MAX + 1e-12)
    assert np.all((res.x[:, 2] >= Z_MIN - 1e-9) & (res.x[:, 2] <= Z_MAX + 1e-9))
    np.testing.assert_allclose(res.x, euler(p, x0, res.u, C()), atol=1e-6)


def test_greedy_uses_the_forecast_coefficients():
    p = setup(GreedyPlanner, target_x=2e5)
    x0 = np.array([0.0, 0.0, 21.5e3])
    # coefficient -2 flips the layers (mean + a * mode = -layer): east is now below
    assert p.plan(x0, 0.0, C(-2.0)).u[0] == pytest.approx(-U_MAX)


def test_greedy_respects_the_ceiling():
    p = setup(GreedyPlanner, target_x=2e5)
    res = p.plan(np.array([0.0, 0.0, Z_MAX - 100.0]), 0.0, C())
    assert res.u[0] == pytest.approx(100.0 / DT)
    assert np.all(res.x[:, 2] <= Z_MAX + 1e-9)


def test_greedy_inside_the_radius_prefers_calm_air():
    p = setup(GreedyPlanner, target_x=0.0)
    res = p.plan(np.array([0.0, 0.0, 22.0e3]), 0.0, C())
    assert res.u[0] > 0.5  # toward the calm interface at 22.5 km
    p2 = setup(GreedyPlanner, target_x=0.0, calm_inside=False)
    assert p2.plan(np.array([0.0, 0.0, 22.0e3]), 0.0, C()).success


@pytest.mark.parametrize("cls", [HoldPlanner, GreedyPlanner])
def test_non_finite_inputs_do_not_raise(cls):
    p = setup(cls)
    bad = C()
    bad[0, 0] = np.nan
    res = p.plan(np.array([0.0, 0.0, 21e3]), 0.0, bad)
    assert not res.success and np.all(res.u == 0.0) and np.all(np.isfinite(res.x))
    res = p.plan(np.array([0.0, 0.0, 21e3]), 0.0, np.zeros((N + 1, 4)))
    assert not res.success


def test_planner_menu_is_one_option_per_algorithm_with_every_parameter():
    import inspect

    from hydra.utils import instantiate
    from omegaconf import OmegaConf

    from helpers.configs import PLANNER_CONF, planner_yaml

    names = {f.stem for f in PLANNER_CONF.glob("*.yaml")}
    assert names == {"hold", "greedy", "sqp", "rti", "dp", "dp_forward"}
    assert {f.stem for f in (PLANNER_CONF / "cost").glob("*.yaml")} == {"quadratic", "twr"}
    for name in sorted(names):
        cfg = planner_yaml(name)
        assert cfg["wind"] == "forecast", name  # every planner: forecast | truth
        planner = instantiate(OmegaConf.create(cfg))
        assert isinstance(planner, Planner) and planner.horizon_h == cfg["horizon_h"]
        assert planner.wind == "forecast" and not planner.uses_truth
        params = set(inspect.signature(type(planner).__init__).parameters) - {"self"}
        assert params == set(cfg) - {"_target_"}, name  # every parameter is in the yaml


def test_greedy_column_search_heads_for_the_best_layer_beyond_one_step():
    p = setup(GreedyPlanner, target_x=2e5, search="column", n_candidates=27)
    res = p.plan(np.array([0.0, 0.0, 17.0e3]), 0.0, C())  # deep in the westward layer
    assert res.u[0] == pytest.approx(U_MAX)
    assert np.all(res.u >= -1e-12) and res.x[-1, 2] > 17.0e3 + 0.9 * N * DT * U_MAX


def _rate_table(tmp_path, discrete=False):
    from romexp.sim.actuator import RateTable

    p = tmp_path / "rates.csv"
    p.write_text("altitude_km,climb_mps,sink_mps\n15,0.2,0.6\n30,0.5,0.1\n")
    return RateTable(str(p), discrete=discrete)


def setup_actuated(cls, actuator, target_x=2e5, **kw):
    p = cls(horizon_h=N * DT / 3600.0, **kw)
    p.setup(
        PlanningContext(
            basis=basis_two_layer(),
            dt=DT,
            n_steps=N,
            target=np.array([target_x, 0.0]),
            z_min=Z_MIN,
            z_max=Z_MAX,
            u_max=actuator.u_max,
            radius=5e4,
            actuator=actuator,
        )
    )
    return p


@pytest.mark.parametrize("search", ["step", "column"])
@pytest.mark.parametrize("target_x", [2e5, -2e5])
def test_greedy_respects_altitude_dependent_rates(tmp_path, search, target_x):
    act = _rate_table(tmp_path)
    p = setup_actuated(GreedyPlanner, act, target_x=target_x, search=search, n_candidates=21)
    x0 = np.array([0.0, 0.0, 21.5e3 if target_x > 0 else 23.5e3])
    res = p.plan(x0, 0.0, C())
    lo, hi = act.bounds(res.x[:-1, 2])
    assert np.all(res.u >= lo - 1e-12) and np.all(res.u <= hi + 1e-12)
    # it heads for the better layer at the table's rate of its altitude (the one-step optimum)
    rate = hi[0] if target_x > 0 else lo[0]
    assert res.u[0] == pytest.approx(rate, rel=1e-9)
    assert abs(rate) < U_MAX  # not the symmetric bound


def test_greedy_discrete_returns_only_commands(tmp_path):
    act = _rate_table(tmp_path, discrete=True)
    for target_x, x0z in ((2e5, 21.5e3), (-2e5, 23.5e3), (2e5, Z_MAX - 50.0)):
        p = setup_actuated(GreedyPlanner, act, target_x=target_x)
        res = p.plan(np.array([0.0, 0.0, x0z]), 0.0, C())
        cmds = act.commands(res.x[:-1, 2])
        assert np.isclose(res.u[:, None], cmds).any(axis=1).all()
        assert np.all((res.x[:, 2] >= Z_MIN - 1e-9) & (res.x[:, 2] <= Z_MAX + 1e-9))
    p = setup_actuated(GreedyPlanner, act, target_x=2e5)
    assert p.plan(np.array([0.0, 0.0, 21.5e3]), 0.0, C()).u[0] == pytest.approx(act.bounds(21.5e3)[1])
