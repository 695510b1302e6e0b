"""BLE's simplex forecast error (romexp.sim.wind_error): BLE's own draws reproduce the strato set's truth,
point and grid evaluation agree, its statistics are BLE's, and the continuous truth drives the simulator."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from romexp.agent.simple import StayController
from romexp.sim import pressure_balloon as pb
from romexp.sim.wind_error import SimplexWindError

ROOT = Path(__file__).resolve().parents[2]
STRATO = ROOT.parent / "shared" / "data" / "strato"
STARTS = ROOT / "benchmarks" / "results" / "ble_runs" / "starts.json"


def ble_draws(seed: int) -> dict:
    """The error's draws BLE made for seed (recorded by ``worker.py --agent initial``)."""
    return json.loads(STARTS.read_text())["agents"]["ble_starts"]["results"][str(seed)]["initial"]["noise"]


@pytest.mark.skipif(not STRATO.is_dir(), reason="the shared strato set is not beside the repository")
@pytest.mark.parametrize("k", [0, 9])
def test_ble_draws_reproduce_the_strato_truth_at_its_nodes(k):
    # the strato files are BLE's forecast and BLE's get_ground_truth at the nodes, stored to 0.01 m/s
    ep = pb.strato_episode(STRATO, k)
    err = SimplexWindError.from_record(ble_draws(ep["seed"]))
    tr, fc = ep["truth"], ep["forecast"]
    got = err.grid(tr.x.values / 1e3, tr.y.values / 1e3, tr.pressure.values, tr.time.values[:48] / 3600)
    want = np.stack([tr.u.values - fc.u.values, tr.v.values - fc.v.values], -1)[:48]
    assert np.abs(got - want).max() < 0.0101  # two values rounded to 0.01 (plus float32)
    assert want.std() > 0.8  # an error of BLE's size (about 1 m/s), not a vanishing one
    other = SimplexWindError.from_record(ble_draws(ep["seed"] + 1))  # a wrong seed's draws do not
    assert (
        np.abs(
            other.grid(tr.x.values[:5] / 1e3, tr.y.values[:5] / 1e3, tr.pressure.values, [0.0, 7.0])
            - want[[0, 7], :, :5, :5]
        ).max()
        > 1.0
    )


def test_point_and_grid_agree_and_follow_bles_weighting():
    err = SimplexWindError.random(np.random.default_rng(3))
    xs, ys, ps, ts = (
        np.array([-310.0, 12.5]),
        np.array([44.0, 480.0, -90.0]),
        np.array([5100.0, 9876.5]),
        np.array([0.0, 31.2]),
    )
    g = err.grid(xs, ys, ps, ts)
    assert g.shape == (2, 2, 3, 2, 2)
    for it, t in enumerate(ts):
        for ip, p in enumerate(ps):
            for iy, y in enumerate(ys):
                for ix, x in enumerate(xs):
                    assert err.at(x, y, p, t) == pytest.approx(g[it, ip, iy, ix], abs=1e-12)
    # BLE's weighting by hand for u at one point: sum w_i n_i / sum w * sqrt(sum w / sum w^2) * sqrt(1.02 / 0.0569)
    import opensimplex

    from romexp.sim.wind_error import U_HARMONICS

    x, y, p, t = 12.5, 480.0, 9876.5, 31.2
    ws = [h[0] for h in U_HARMONICS]
    s = 0.0
    for (w, sx, sy, sp, st), d in zip(U_HARMONICS, err.draws["u"], strict=True):
        o = d.offsets
        s += w * opensimplex.OpenSimplex(seed=d.seed).noise4(x / sx + o[0], y / sy + o[1], p / sp + o[2], t / st + o[3])
    want = s / sum(ws) * math.sqrt(sum(ws) / sum(w * w for w in ws)) * math.sqrt(1.02 / 0.0569)
    assert err.at(x, y, p, t)[0] == pytest.approx(want, rel=1e-12)


def test_random_draws_have_bles_statistics():
    # over many draws the error's variance is BLE's design value, about 1 (m/s)^2 per component, with
    # short correlation in pressure (hundreds of Pa) and long in time (hours)
    rng = np.random.default_rng(0)
    xs, ps = np.linspace(-500.0, 500.0, 11), np.linspace(5000.0, 14000.0, 37)
    errs = [SimplexWindError.random(rng).grid(xs, xs, ps, np.array([0.0, 1.0, 12.0])) for _ in range(12)]
    e = np.stack(errs)  # (draw, t, p, y, x, 2)
    rms = np.sqrt((e**2).mean(axis=(0, 1, 2, 3, 4)))
    assert rms == pytest.approx([1.0, 1.0], abs=0.25)

    def corr(a, b):
        return float((a * b).mean() / np.sqrt((a * a).mean() * (b * b).mean()))

    assert corr(e[:, 0], e[:, 1]) > 0.9  # an hour apart
    assert corr(e[:, :, :-4], e[:, :, 4:]) < 0.5  # 1000 Pa apart: the strato files' level spacing


def test_bad_record_is_one_clear_error():
    with pytest.raises(ValueError, match=r"noise record: need u and v lists of \[seed, ox, oy, op, ot\]"):
        SimplexWindError.from_record({"u": [[1, 0.0, 0.0, 0.0, 0.0]] * 5})
    with pytest.raises(ValueError, match="draws: need 'u' and 'v' with 5 harmonics"):
        SimplexWindError.from_record({"u": [[1, 0.0, 0.0, 0.0, 0.0]] * 4, "v": [[1, 0.0, 0.0, 0.0, 0.0]] * 5})
    rec = SimplexWindError.random(np.random.default_rng(1)).record()
    assert SimplexWindError.from_record(rec).record() == rec


def test_the_continuous_truth_moves_the_balloon_and_is_what_it_measures():
    # a uniform forecast plus the error: the first step's drift is forecast + error at the start point
    x = np.linspace(-600.0, 600.0, 5)
    p = np.linspace(5000.0, 13000.0, 5)
    t = np.arange(50, dtype=float)
    from romexp.agent.pressure import forecast_from_grid

    U = np.full((5, 5, 5, 50), 4.0)
    fc = forecast_from_grid(U, np.full_like(U, -3.0), x, x, p, t)
    err = SimplexWindError.random(np.random.default_rng(7))
    truth = pb.ForecastPlusError(fc, err)
    seen = []

    class Recorder(StayController):
        def act(self, state):
            seen.append(state)
            return super().act(state)

    import datetime as dt

    ep = {"forecast": fc, "truth": fc, "start": dt.datetime(2024, 1, 1, tzinfo=dt.UTC), "lat_deg": 0.0, "lon_deg": 0.0}
    r = pb.run_episode(Recorder(), ep, (-20.0, 30.0, 8000.0), 6000.0, max_steps=3, truth=truth)
    w0 = np.array([4.0, -3.0]) + err.at(-20.0, 30.0, 8000.0, 0.0)
    assert seen[1]["measured"]["u"] == pytest.approx(w0[0], abs=1e-9)
    assert seen[1]["measured"]["v"] == pytest.approx(w0[1], abs=1e-9)
    assert seen[1]["x_km"] == pytest.approx(-20.0 + w0[0] * pb.STEP_S / 1e3, abs=1e-9)
    assert np.hypot(*(w0 - [4.0, -3.0])) > 0.01 and r["steps"] == 3
    # the ceiling's planning grid holds the same truth at its nodes
    g = truth.grid(fc, np.array([5000.0, 8000.0, 8250.0]))
    assert g.u.sel(time=3600.0, pressure=8250.0).values[2, 1] == pytest.approx(
        truth(-300e3, 0.0, 8250.0, 3600.0)[0], abs=1e-9
    )
