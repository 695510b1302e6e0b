"""Actuators (romexp.sim.actuator), the scenario's actuator and the loop applying it, effort metrics."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from helpers.models import KnownROM, ScriptedPlanner, dataset_from_basis
from romexp.data.contract import FlowData
from romexp.estimators import OracleEstimator
from romexp.metrics import compute_metrics
from romexp.metrics.closed_loop import effort
from romexp.sim import Scenario, run_closed_loop
from romexp.sim.actuator import DEFAULT_TABLE, ActuatorError, RateTable, Symmetric
from romexp.sim.scenario import ScenarioError

TABLE = """# a comment line, then rows out of order and an extra column
pressure_hpa,altitude_km,climb_mps,sink_mps,n
60,19.0,0.30,0.20,1
100,16.0,0.40,0.10,1
80,17.0,0.50,0.30,1
"""


@pytest.fixture
def table(tmp_path) -> Path:
    p = tmp_path / "rates.csv"
    p.write_text(TABLE)
    return p


def test_symmetric_bounds_apply_commands():
    a = Symmetric(0.8)
    z = np.array([15e3, 20e3, 25e3])
    lo, hi = a.bounds(z)
    np.testing.assert_array_equal(lo, -0.8) and np.testing.assert_array_equal(hi, 0.8)
    np.testing.assert_array_equal(a.apply([-3.0, 0.3, 2.0], z), [-0.8, 0.3, 0.8])
    np.testing.assert_allclose(a.commands(20e3, 5), [-0.8, -0.4, 0.0, 0.4, 0.8])
    assert a.commands(z, 3).shape == (3, 3)
    d = Symmetric(0.8, discrete=True)
    np.testing.assert_array_equal(d.apply([-0.5, -0.3, 0.39, 0.41, 2.0], 20e3), [-0.8, 0.0, 0.0, 0.8, 0.8])
    np.testing.assert_allclose(d.commands(20e3, 7), [-0.8, 0.0, 0.8])  # discrete: always its 3
    with pytest.raises(ActuatorError, match="u_max_mps"):
        Symmetric(0.0)
    with pytest.raises(ActuatorError, match="odd"):
        a.commands(20e3, 4)


def test_rate_table_interpolates_and_holds_outside(table):
    a = RateTable(str(table))
    assert a.altitude_range == (16e3, 19e3) and a.u_max == 0.5
    z = np.array([15e3, 16e3, 16.5e3, 17e3, 18.5e3, 19e3, 25e3])
    lo, hi = a.bounds(z)
    np.testing.assert_allclose(hi, [0.40, 0.40, 0.45, 0.50, 0.35, 0.30, 0.30])
    np.testing.assert_allclose(lo, [-0.10, -0.10, -0.20, -0.30, -0.225, -0.20, -0.20])
    np.testing.assert_allclose(a.apply(np.full(z.size, 9.0), z), hi)
    np.testing.assert_allclose(a.apply(np.full(z.size, -9.0), z), lo)
    np.testing.assert_allclose(a.apply(0.1, 17e3), 0.1)
    np.testing.assert_allclose(a.commands(16.5e3, 5), [-0.2, -0.1, 0.0, 0.225, 0.45])
    np.testing.assert_allclose(RateTable(str(table), scale=2.0).bounds(17e3)[1], 1.0)


def test_discrete_rate_table_applies_only_its_commands(table):
    a = RateTable(str(table), discrete=True)
    rng = np.random.default_rng(0)
    z = rng.uniform(15e3, 20e3, 500)
    u = rng.uniform(-1.0, 1.0, 500)
    out = a.apply(u, z)
    cmds = a.commands(z)  # (500, 3): down, stay, up
    assert cmds.shape == (500, 3) and np.all(cmds[:, 1] == 0.0)
    is_cmd = np.isclose(out[:, None], cmds).any(axis=1)
    assert is_cmd.all()
    nearest = cmds[np.arange(500), np.argmin(np.abs(cmds - u[:, None]), axis=1)]
    np.testing.assert_allclose(out, nearest)


def test_rate_table_bad_input_one_clear_error(table, tmp_path):
    with pytest.raises(ActuatorError, match="no such file"):
        RateTable(str(tmp_path / "missing.csv"))
    bad = tmp_path / "bad.csv"
    bad.write_text("altitude_km,climb_mps\n16,0.3\n")
    with pytest.raises(ActuatorError, match=r"missing column.*sink_mps"):
        RateTable(str(bad))
    bad.write_text("altitude_km,climb_mps,sink_mps\n16,0.3,-0.1\n")
    with pytest.raises(ActuatorError, match=">= 0"):
        RateTable(str(bad))
    a = RateTable(str(table))
    with pytest.raises(ActuatorError, match=r"rates.csv.*\[16, 19\] km.*band \[15, 20\] km"):
        a.check_band(15e3, 20e3)
    a.check_band(16e3, 19e3)
    RateTable(str(table), tolerance_km=1.0).check_band(15e3, 20e3)


def test_shipped_table_resolves_from_any_directory(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    a = RateTable(DEFAULT_TABLE)
    lo, hi = a.altitude_range
    assert (lo, hi) == pytest.approx((14.89e3, 19.69e3))
    assert a.bounds(19.69e3)[1] == pytest.approx(0.341) and a.bounds(19.69e3)[0] == pytest.approx(-0.279)
    shared = Path("/work/shared/data/strato/actuator_rates.csv")
    if shared.exists():  # the shipped copy is the shared table
        np.testing.assert_allclose(
            RateTable(str(shared)).bounds(np.linspace(14e3, 20e3, 31)), a.bounds(np.linspace(14e3, 20e3, 31))
        )


def test_scenario_actuator_default_mismatch_and_band(table, grid):
    sc = Scenario()
    assert isinstance(sc.actuator, Symmetric) and sc.u_max == sc.u_max_mps == 1.0
    assert Scenario(u_max_mps=2.5).actuator.u_max == 2.5
    with pytest.raises(ScenarioError, match=r"differs from scenario\.u_max_mps"):
        Scenario(u_max_mps=2.0, actuator=Symmetric(1.0))
    with pytest.raises(ScenarioError, match="actuator"):
        Scenario(actuator="up")
    # band known in km: refused at construction, before any data
    with pytest.raises(ActuatorError, match=r"rates.csv.*band \[15, 25\] km"):
        Scenario(alt_min_km=15.0, alt_max_km=25.0, actuator=RateTable(str(table)))
    ok = Scenario(alt_min_km=16.0, alt_max_km=19.0, start_alt_km=17.0, actuator=RateTable(str(table)))
    assert ok.u_max == 0.5
    # band from the data (15-30 km): refused by altitude_bounds / check_domain
    sc = Scenario(start_alt_km=17.0, actuator=RateTable(str(table)))
    with pytest.raises(ActuatorError, match=r"band \[15, 30\] km"):
        sc.check_domain(grid)


def test_hydra_actuator_options_compose():
    from hydra import compose, initialize_config_dir
    from hydra.utils import instantiate

    from romexp.app import CONF_DIR

    def build(*ov):
        with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
            return instantiate(compose("config", overrides=list(ov)).scenario, _convert_="all")

    assert build("scenario.u_max_mps=2").actuator.u_max == 2.0  # u_max_mps keeps working
    band = ["scenario.alt_min_km=15", "scenario.alt_max_km=19.5", "scenario.start_alt_km=17"]
    rt = build("scenario/actuator=rate_table", *band).actuator
    assert isinstance(rt, RateTable) and not rt.discrete
    assert build("scenario/actuator=rate_table_discrete", *band).actuator.discrete
    assert build("scenario/actuator=symmetric_discrete").actuator.discrete
    with pytest.raises(Exception, match="covers altitudes"):
        build("scenario/actuator=rate_table", "scenario.alt_min_km=15", "scenario.alt_max_km=25")


@pytest.mark.parametrize("discrete", [False, True])
def test_closed_loop_applies_the_rate_table(basis, table, discrete):
    """A planner asking +5 then -5 m/s climbs at climb(z_k) and sinks at sink(z_k), step by step."""
    basis.mean[0], basis.mean[1] = 3.0, 0.0
    n = basis.n_modes
    ds = dataset_from_basis(basis, np.zeros((6, n)))
    model = KnownROM(basis, np.zeros(n), np.zeros((n, n)), np.zeros((n, n, n)))
    act = RateTable(str(table), discrete=discrete)
    sc = Scenario(
        duration_h=4.0,
        dt_min=10.0,
        start_km=(0.0, 0.0),
        start_alt_km=16.0,
        alt_min_km=16.0,
        alt_max_km=19.0,
        n_sensors=2,
        noise_mps=0.0,
        actuator=act,
    )
    for req in (5.0, -5.0):
        planner = ScriptedPlanner(u=req)
        res = run_closed_loop(FlowData(ds, ds), model, OracleEstimator(), planner, sc)
        assert planner.ctx.actuator is act and planner.ctx.u_max == 0.5
        z = res.x[:, 2]
        lo, hi = act.bounds(z[:-1])
        np.testing.assert_allclose(res.u, hi if req > 0 else lo, rtol=1e-12)
        np.testing.assert_allclose(z[1:], np.clip(z[:-1] + 600.0 * res.u, 16e3, 19e3), atol=1e-6)
        m = compute_metrics(res)
        up = res.u > 0.005
        assert m["climb_h"] == pytest.approx(np.count_nonzero(up) / 6) and m["mean_abs_u_mps"] > 0.1


def test_effort_metrics_by_hand():
    class R:
        t = np.arange(6) * 600.0
        u = np.array([0.5, 0.005, -0.2, 0.0, 0.3])
        u_max = 1.0

    e = effort(R())
    assert e["climb_h"] == pytest.approx(2 * 600 / 3600) and e["sink_h"] == pytest.approx(600 / 3600)
    assert e["climb_frac"] == pytest.approx(0.4) and e["sink_frac"] == pytest.approx(0.2)
    assert e["mean_abs_u_mps"] == pytest.approx(1.005 / 5)
