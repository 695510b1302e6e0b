"""The three-action pressure navigator, flown in romexp's own simulator on made-up worlds."""

from __future__ import annotations

import datetime as dt

import numpy as np
import pytest

from helpers.pressure_world import START, P, world
from romexp.agent.pressure import PressureNavigator, PressureNavigatorError, forecast_from_grid
from romexp.agent.simple import StayController
from romexp.ble.controller import NavigatorController
from romexp.estimators.error_gp import ErrorGP
from romexp.sim import pressure_balloon as pb
from romexp.sim.sun import PressureRates


def small_nav(correction=None) -> PressureNavigator:
    return PressureNavigator(
        correction=correction, half_width_km=300.0, window_km=150.0, n_levels=13, p_top_pa=6000.0, horizon_h=3.0
    )


def fly(nav, forecast, truth, start=(150.0, 0.0, 9500.0), steps=240):
    ep = {"forecast": forecast, "truth": truth, "start": START, "lat_deg": 0.0, "lon_deg": 0.0}
    return pb.run_episode(
        NavigatorController(nav), ep, start, 6000.0, max_steps=steps, p_floor_pa=11900.0, p_low_pa=11800.0
    )


def test_it_takes_the_layer_that_blows_home_and_stays():
    fc = world([5.0, 5.0, 5.0, 0.0, -8.0, -8.0, -8.0])  # home below 10 kPa, calm at 9 kPa
    r = fly(small_nav(), fc, fc)
    stay = pb.run_episode(
        StayController(), {"forecast": fc, "truth": fc, "start": START, "lat_deg": 0.0, "lon_deg": 0.0},
        (150.0, 0.0, 9500.0), 6000.0, max_steps=240, p_floor_pa=11900.0, p_low_pa=11800.0,
    )  # fmt: skip
    assert r["actions_down_stay_up"][0] > 0  # it went down
    assert r["twr50"] > stay["twr50"] + 0.15  # stay drifts home at 4 m/s, and on through the station
    # 100 km to go at 8 m/s (3.5 h of 12), then it stays within the radius
    assert r["twr50"] > 0.55 and r["final_dist_km"] < 50.0


def test_the_measured_error_is_worth_it():
    """The forecast says 6-8 kPa blow home and 9-12 kPa away; the truth is the reverse. Flying the
    raw forecast the balloon climbs to 8 kPa and is carried off; correcting the forecast with what
    it measures on the way, it goes back down to the layer that blows home."""
    fc = world([-8.0, -8.0, -8.0, 2.0, 2.0, 2.0, 2.0])
    truth = world([8.0, 8.0, 8.0, -8.0, -8.0, -8.0, -8.0])
    raw = fly(small_nav(), fc, truth)
    gp = ErrorGP(length_scale_km=300.0, length_scale_pa=700.0, time_scale_h=6.0)
    corrected = fly(small_nav(gp), fc, truth)
    assert raw["twr50"] < 0.2
    assert corrected["twr50"] > raw["twr50"] + 0.3
    assert gp.n_points > 0


def test_reset_and_act_errors_name_the_argument():
    fc = world([1.0] * P.size, hours=5)
    nav = small_nav()
    with pytest.raises(PressureNavigatorError, match="act: call reset"):
        nav.act(0.0, (0.0, 0.0, 8000.0))
    with pytest.raises(PressureNavigatorError, match="do not cover the episode"):
        nav.reset(fc, 0.0, 0.0, START, 48 * 3600.0, 11800.0)
    with pytest.raises(PressureNavigatorError, match="start="):
        nav.reset(fc, 0.0, 0.0, "2024-01-01", 3600.0, 11800.0)
    with pytest.raises(PressureNavigatorError, match=r"navigator\.horizon_h"):
        PressureNavigator(horizon_h=1.1, stage_min=15.0)
    with pytest.raises(PressureNavigatorError, match=r"navigator\.correction"):
        PressureNavigator(correction=object())
    nav.reset(fc, 0.0, 0.0, START, 3600.0, 11800.0)
    with pytest.raises(PressureNavigatorError, match="position="):
        nav.act(0.0, (0.0, 8000.0))
    cmd = nav.act(0.0, (0.0, 0.0, 8000.0))  # no measurement yet: fine
    assert cmd.action in (0, 1, 2) and cmd.q.shape == (3,)


def test_ceiling_is_learned_from_a_vent_that_does_not_rise():
    fc = world([1.0] * P.size, hours=5)
    nav = small_nav()
    nav.reset(fc, 0.0, 0.0, START, 3600.0, 11800.0)
    c0 = nav.ceiling
    nav._prev = (6400.0, 0.0, 2)  # vented at 6.4 kPa ...
    nav.act(180.0, (0.0, 0.0, 6400.0))  # ... and is still there: the ceiling is here
    assert nav.ceiling == pytest.approx(6400.0) and c0 < 6400.0


def test_a_spread_replan_gives_the_plan_made_at_once():
    """``spread`` computes a scheduled replan's stages over the acts before it; on the raw forecast
    (nothing new to learn in between) the plan installed equals the one made at once, and the
    acts decide the same; no act of the spread run pays for a whole horizon."""
    rng = np.random.default_rng(5)
    x = np.linspace(-600.0, 600.0, 13)
    t = np.arange(13, dtype=float)
    u = rng.normal(0.0, 8.0, size=(13, 13, P.size, t.size))
    fc = forecast_from_grid(u, rng.normal(0.0, 8.0, size=u.shape), x, x, P, t)
    navs = [
        PressureNavigator(half_width_km=300.0, window_km=150.0, n_levels=13, p_top_pa=6000.0, horizon_h=3.0, spread=n)
        for n in (1, 4)
    ]
    for nav in navs:
        nav.reset(fc, 0.0, 0.0, START, 12 * 3600.0, 11900.0)
    pos = (20e3, -10e3, 9000.0)
    stages = []
    for k in range(31):  # acts every 3 min: replans at 0, 30, 60, 90 min
        cmds = [nav.act(180.0 * k, pos) for nav in navs]
        stages.append([c.n_stages for c in cmds])
        assert cmds[0].action == cmds[1].action
        np.testing.assert_allclose(cmds[0].q, cmds[1].q, rtol=0, atol=1e-12)
        assert navs[0].t_plan_ == navs[1].t_plan_
        np.testing.assert_array_equal(navs[0].local_, navs[1].local_)
    assert navs[0].n_replans_ == navs[1].n_replans_ == 4
    at_once, spread = np.array(stages).T
    assert list(np.flatnonzero(at_once)) == [0, 10, 20, 30] and set(at_once[at_once > 0]) == {12}
    assert spread[0] == 12 and spread[1:].max() == 3 and spread.sum() == at_once.sum()  # 12 stages in 4 acts
    with pytest.raises(PressureNavigatorError, match=r"navigator\.spread=0"):
        PressureNavigator(spread=0)


NIGHT = dt.datetime(2024, 1, 1, 0, tzinfo=dt.UTC)  # lat 0, lon 0: the sun below -5 deg until ~05:40 UTC


def _fly_at_night(nav, rates, steps=100):
    fc = world([5.0, 5.0, 5.0, 0.0, -8.0, -8.0, -8.0])  # home below 10 kPa: it pumps
    ep = {"forecast": fc, "truth": fc, "start": NIGHT, "lat_deg": 0.0, "lon_deg": 0.0}
    return pb.run_episode(
        NavigatorController(nav), ep, (150.0, 0.0, 9500.0), 6000.0, rates=rates, max_steps=steps,
        p_floor_pa=11900.0, p_low_pa=11800.0,
    )  # fmt: skip


def test_the_pump_rate_is_learned_in_flight():
    """The balloon pumps twice as fast as the navigator's table: after a pump step the navigator
    measures the ratio 2 (same pressure bin and night bin: exactly), and its factor relaxes to 1 in
    log with pump_memory_h; with the table right the learning changes nothing."""
    fast = PressureRates()
    fast.down = fast.down * 2.0
    nav = PressureNavigator(
        half_width_km=300.0, window_km=150.0, n_levels=13, p_top_pa=6000.0, horizon_h=3.0, pump_memory_h=0.5
    )
    r = _fly_at_night(nav, fast)
    assert r["actions_down_stay_up"][0] > 0
    assert nav.pump_ratio_ == pytest.approx(2.0, rel=1e-9)
    _, t_obs = nav._pump
    assert nav.pump_factor(t_obs) == pytest.approx(2.0, rel=1e-9)
    assert nav.pump_factor(t_obs + 1800.0) == pytest.approx(2.0 ** np.exp(-1.0), rel=1e-9)
    assert nav.pump_factor(t_obs + 48 * 3600.0) == pytest.approx(1.0, abs=1e-9)
    assert small_nav().pump_factor(0.0) == 1.0  # without pump_memory_h: the table
    same = [
        _fly_at_night(PressureNavigator(half_width_km=300.0, window_km=150.0, n_levels=13, p_top_pa=6000.0,
                                        horizon_h=3.0, pump_memory_h=m), PressureRates())
        for m in (None, 0.5)
    ]  # fmt: skip
    assert same[0]["actions_down_stay_up"] == same[1]["actions_down_stay_up"] and same[0]["twr50"] == same[1]["twr50"]
    assert same[0]["final_dist_km"] == pytest.approx(same[1]["final_dist_km"], abs=1e-9)
    with pytest.raises(PressureNavigatorError, match=r"navigator\.pump_memory_h=0"):
        PressureNavigator(pump_memory_h=0)
