"""romexp's own pressure-balloon simulator: motion, pressure rates, safety rule, strato episodes."""

from __future__ import annotations

import datetime as dt
from pathlib import Path

import numpy as np
import pytest

from romexp.agent.pressure import forecast_from_grid
from romexp.agent.simple import StayController
from romexp.sim import pressure_balloon as pb
from romexp.sim.sun import PressureRates, solar_elevation_deg, unix_seconds

STRATO = Path(__file__).resolve().parents[3] / "shared" / "data" / "strato"
START = dt.datetime(2024, 1, 1, 12, tzinfo=dt.UTC)


def uniform(u=4.0, v=-3.0):
    x = np.linspace(-600.0, 600.0, 5)
    p = np.linspace(5000.0, 13000.0, 5)
    t = np.arange(50, dtype=float)
    U = np.full((5, 5, 5, 50), u)
    return forecast_from_grid(U, np.full_like(U, v), x, x, p, t)


class Always:
    def __init__(self, a):
        self.a = a

    def begin(self, env):
        self.env = env

    def act(self, state):
        return self.a


def episode(ds):
    return {"forecast": ds, "truth": ds, "start": START, "lat_deg": 10.0, "lon_deg": 20.0}


def test_drift_and_twr_in_a_uniform_wind():
    ds = uniform()
    r = pb.run_episode(StayController(), episode(ds), (-20.0, 30.0, 8000.0), 6000.0, max_steps=100)
    T = 100 * pb.STEP_S
    assert r["final_dist_km"] == pytest.approx(np.hypot(-20.0 + 4.0 * T / 1e3, 30.0 - 3.0 * T / 1e3), rel=1e-12)
    # inside 50 km while |(-20 + 0.72 k, 30 - 0.54 k)| <= 50, k = 1..100 steps of 0.72 / 0.54 km
    k = np.arange(1, 101)
    inside = np.hypot(-20.0 + 0.72 * k, 30.0 - 0.54 * k) <= 50.0
    assert r["twr50"] == pytest.approx(inside.mean())


def test_pressure_follows_the_rates_the_ceiling_and_the_safety_rule():
    ds = uniform(0.0, 0.0)
    rates = PressureRates()
    ctrl = Always(2)
    r = pb.run_episode(ctrl, episode(ds), (0.0, 0.0, 9000.0), 7000.0, rates=rates, max_steps=1)
    el = solar_elevation_deg(10.0, 20.0, unix_seconds(START))
    up, _ = rates.rates(9000.0, el)
    assert r["actions_down_stay_up"] == [0, 0, 1]
    # many vents: the pressure stops at the ceiling
    states = []

    class Log(Always):
        def act(self, state):
            states.append(state["pressure_pa"])
            return 2

    pb.run_episode(Log(2), episode(ds), (0.0, 0.0, 9000.0), 7000.0, rates=rates, max_steps=120)
    assert states[1] == pytest.approx(9000.0 - float(up) * pb.STEP_S)
    assert min(states) == pytest.approx(7000.0) and np.all(np.diff(states) <= 0)
    # below the floor the safety rule vents whatever is commanded
    states.clear()

    class Down(Always):
        def act(self, state):
            states.append(state["pressure_pa"])
            return 0

    pb.run_episode(Down(0), episode(ds), (0.0, 0.0, 11_600.0), 6000.0, rates=rates, max_steps=3)
    assert states[1] < states[0]


def test_noise_is_seeded_and_measured_at_the_start_of_the_step():
    ds = uniform()
    seen = []

    class Rec(Always):
        def act(self, state):
            seen.append(state["measured"])
            return 1

    pb.run_episode(Rec(1), episode(ds), (0.0, 0.0, 8000.0), 6000.0, max_steps=3, noise_mps=0.5, seed=4)
    assert seen[0] is None
    assert seen[1]["x_km"] == 0.0 and seen[1]["time_s"] == 0.0
    assert seen[1]["u"] != 4.0
    again = []

    class Rec2(Rec):
        def act(self, state):
            again.append(state["measured"])
            return 1

    pb.run_episode(Rec2(1), episode(ds), (0.0, 0.0, 8000.0), 6000.0, max_steps=3, noise_mps=0.5, seed=4)
    assert again[1] == seen[1]


@pytest.mark.skipif(not STRATO.is_dir(), reason="the shared strato set is not beside the checkout")
def test_strato_episode_grid_and_padding():
    ep = pb.strato_episode(STRATO, 0)
    x = ep["truth"].x.values / 1e3
    np.testing.assert_allclose(np.diff(x), 50.0, rtol=2e-3)  # the set's 50-km grid in its own km
    np.testing.assert_allclose(np.diff(ep["truth"].y.values / 1e3), 50.0, rtol=1e-6)  # float32 latitudes
    assert ep["truth"].time.values[-1] == 48 * 3600.0  # held from 47 h
    assert ep["seed"] == 1000
    with pytest.raises(ValueError, match="episode 99"):
        pb.strato_episode(STRATO, 99)


def test_pump_spread_statistics_and_its_effect_on_the_pressure():
    """PumpSpread: log factors = b + OU; b's std across episodes, the OU's stationary std and lag
    correlation phi^k (phi = exp(-180 s / tau)); in the simulator the pump moves the pressure by the
    table's rate times the factor, step by step, and the spread's own stream leaves the rest alone."""
    spread = pb.PumpSpread(sigma_episode=0.3, sigma_step=0.25, tau_h=1.0)
    rng = np.random.default_rng(0)
    b = np.log(np.stack([pb.PumpSpread(0.3, 0.0).factors(rng, 50) for _ in range(4000)]))
    assert np.ptp(b, axis=1).max() == 0.0 and np.std(b[:, 0]) == pytest.approx(0.3, rel=0.05)
    w = np.log(np.stack([pb.PumpSpread(0.0, 0.25, 1.0).factors(rng, 200) for _ in range(4000)]))
    assert np.std(w) == pytest.approx(0.25, rel=0.03)  # stationary from the first step
    lag = 20  # 1 h = tau: correlation exp(-1)
    c = np.mean(w[:, :-lag] * w[:, lag:]) / np.mean(w * w)
    assert c == pytest.approx(np.exp(-180.0 * lag / 3600.0), abs=0.03)
    both = np.log(np.stack([spread.factors(rng, 1) for _ in range(4000)]))
    assert np.std(both) == pytest.approx(np.hypot(0.3, 0.25), rel=0.05)
    with pytest.raises(ValueError, match=r"pump_spread\.tau_h=0"):
        pb.PumpSpread(tau_h=0)
    # in the simulator, always down from 8 kPa: each step moves p by rate(p, sun) x factor_k x 180 s
    rates = PressureRates()
    ds = uniform()
    ep = episode(ds)
    n = 12
    r0 = pb.run_episode(Always(0), ep, (0.0, 0.0, 8000.0), 6000.0, rates=rates, max_steps=n, seed=3)
    r1 = pb.run_episode(Always(0), ep, (0.0, 0.0, 8000.0), 6000.0, rates=rates, max_steps=n, seed=3, pump_spread=spread)
    f = spread.factors(np.random.default_rng([3, 1]), n)
    p, t0 = 8000.0, unix_seconds(START)
    for k in range(n):
        el = float(solar_elevation_deg(10.0, 20.0, t0 + k * 180.0))
        p += rates.rates(np.array([p]), el)[1][0] * f[k] * 180.0
    assert r1["final_pressure_pa"] == pytest.approx(p, rel=1e-12) and r1["p_max_pa"] == r1["final_pressure_pa"]
    assert r0["final_pressure_pa"] != pytest.approx(p, rel=1e-3)  # without the spread: the table's rate
    assert r0["final_dist_km"] == pytest.approx(r1["final_dist_km"], rel=1e-12)  # a uniform wind: same drift
