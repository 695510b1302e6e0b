"""BLE side of ``romexp-ble``: runs episodes in BLE 1.0.1's own simulator (its own virtualenv).

Run by path with BLE's Python (``.ble-venv/bin/python romexp/ble/worker.py ...``); it imports
only the standard library, NumPy and BLE, never romexp (BLE pins numpy 1.24, romexp needs a
newer one). The environment is built and seeded as BLE's ``eval.py`` / ``eval_lib.eval_agent``:
``gym.make('BalloonLearningEnvironment-v0', wind_field_factory=GenerativeWindField,
renderer=None)``, then per seed ``env.seed(s); env.reset()`` and up to 960 steps of 3 min;
TWR50 = the fraction of steps that end within 50 km of the station.

Agents: BLE's own (``station_seeker``, ``perciatelli44``, ``random``; with BLE's Perciatelli
feature vector, exactly as eval_lib calls them) or ``pipe``: a controller in the parent process,
spoken to in JSON lines over this process's stdin/stdout (one message per line):
    -> {"op": "begin", "env": {...}}                 <- {"ok": true}
    -> {"op": "act", "state": {...}}                 <- {"action": 0 | 1 | 2}   (down, stay, up)
    -> {"op": "end", "result": {...}}                <- {"ok": true, "stats": {...}}
and for every agent, after each episode:  -> {"op": "result", "result": {...}}.
``env`` holds the episode's forecast (BLE's VAE forecast grid, ``GenerativeWindField.field``:
u, v on x_km, y_km, pressure_pa, time_h, plus BLE's clipping limits) and the station's place
and start time; ``state`` the balloon's GPS position, pressure, battery, time and the wind it
drifted with over the previous step (None at step 0), i.e. what a real balloon knows. The true
wind and the noise model are never sent.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np

MAX_STEPS = 960  # BLE eval suites' max_episode_length
OBS_SHAPE = (1099,)  # PerciatelliFeatureConstructor.num_features


def _send(out, msg) -> None:
    out.write(json.dumps(msg, default=str) + "\n")
    out.flush()


def _recv(inp):
    line = inp.readline()
    if not line:
        raise SystemExit("romexp-ble worker: the controller closed the pipe")
    return json.loads(line)


def import_like_eval() -> None:
    """BLE's modules in eval.py's order (gin configurables registered before the bindings)."""
    from balloon_learning_environment.env import balloon_env, generative_wind_field, wind_field  # noqa: F401
    from balloon_learning_environment.eval import eval_lib, suites  # noqa: F401
    from balloon_learning_environment.utils import run_helpers  # noqa: F401

    record_noise_seeds()


def record_noise_seeds() -> None:
    """Keep each noise harmonic's OpenSimplex seed on it (``romexp_seed``) when BLE resets it: the
    same ``jax.random.choice`` of the same key as BLE's ``NoisyWindHarmonic.reset`` (a pure function
    of the key, so BLE's own draws are unchanged). With the offsets BLE keeps, these let romexp's own
    simulator evaluate BLE's truth at any point (``romexp.sim.wind_error``)."""
    import jax
    from balloon_learning_environment.env import simplex_wind_noise as swn

    if getattr(swn.NoisyWindHarmonic.reset, "romexp", False):
        return
    reset = swn.NoisyWindHarmonic.reset

    def recording_reset(self, key) -> None:
        reset(self, key)
        self.romexp_seed = int(jax.random.choice(key, 1634753849))

    recording_reset.romexp = True  # type: ignore[attr-defined]
    swn.NoisyWindHarmonic.reset = recording_reset


def noise_record(wind_field) -> dict:
    """The episode's forecast error as ``romexp.sim.wind_error.SimplexWindError.from_record`` reads it:
    per component, per harmonic [seed, x, y, pressure, time offsets]."""
    nm = wind_field._noise_model
    return {
        c: [
            [h.romexp_seed, *(float(getattr(h._offsets, a)) for a in ("x", "y", "pressure", "time"))]
            for h in comp._harmonics
        ]
        for c, comp in (("u", nm.noise_u), ("v", nm.noise_v))
    }


def null_features():
    import gym
    from balloon_learning_environment.env import features

    class NullFeatureConstructor(features.FeatureConstructor):
        """No features: the simulator does not read the feature constructor (trajectories equal)."""

        def __init__(self, forecast, atmosphere):
            del forecast, atmosphere

        def observe(self, observation):
            del observation

        def get_features(self):
            return np.zeros(1, dtype=np.float32)

        @property
        def observation_space(self):
            return gym.spaces.Box(low=-np.inf, high=np.inf, shape=(1,), dtype=np.float32)

    return NullFeatureConstructor


def make_env(features: str):
    import gym
    from balloon_learning_environment.env import generative_wind_field

    kw = {"wind_field_factory": generative_wind_field.GenerativeWindField, "renderer": None}
    if features == "none":
        kw["feature_constructor_factory"] = null_features()
    return gym.make("BalloonLearningEnvironment-v0", **kw)


def forecast_message(gwf) -> dict:
    fs, g = gwf.field_shape, gwf._grid  # the VAE forecast grid BLE's own forecast reads
    f = np.asarray(gwf.field, dtype=np.float64)  # (x, y, pressure, time, 2)
    return {
        "x_km": np.asarray(g[0], float).tolist(),
        "y_km": np.asarray(g[1], float).tolist(),
        "pressure_pa": np.asarray(g[2], float).tolist(),
        "time_h": np.asarray(g[3], float).tolist(),
        "u": np.round(f[..., 0], 5).tolist(),
        "v": np.round(f[..., 1], 5).tolist(),
        "xy_limit_km": float(fs.latlng_displacement_km),
        "p_min_pa": float(fs.min_pressure_pa),
        "p_max_pa": float(fs.max_pressure_pa),
        "horizon_h": float(fs.time_horizon_hours),
    }


def state_message(bs, step, last_action, measured) -> dict:
    return {
        "step": step,
        "x_km": bs.x.kilometers,
        "y_km": bs.y.kilometers,
        "pressure_pa": float(bs.pressure),
        "battery_soc": float(bs.battery_soc),
        "time_s": bs.time_elapsed.total_seconds(),
        "date_time": bs.date_time.isoformat(),
        "last_action": last_action,
        "measured": measured,
    }


class BLEAgent:
    """One of BLE's agents, called exactly as eval_lib does (begin_episode, then step(reward, obs))."""

    def __init__(self, name: str):
        from balloon_learning_environment.agents import agent as base_agent
        from balloon_learning_environment.utils import run_helpers

        run_helpers.bind_gin_variables(name, None, [])
        self.agent = run_helpers.create_agent(name, 3, observation_shape=OBS_SHAPE)
        self.agent.set_mode(base_agent.AgentMode.EVAL)

    def begin(self, obs):
        return self.agent.begin_episode(obs)

    def step(self, reward, obs):
        return self.agent.step(reward, obs)

    def end(self):
        self.agent.end_episode(0.0, False)


def initial_state(bs, atm, wind_field=None) -> dict:
    """Where, when and how an episode starts (the balloon's state after ``env.reset``), and with
    ``wind_field`` the draws of its forecast error (``noise_record``)."""
    from balloon_learning_environment.env.balloon import altitude_safety

    s = state_message(bs, 0, None, None)
    return {
        **{k: s[k] for k in ("x_km", "y_km", "pressure_pa", "battery_soc", "date_time")},
        "lat_deg": bs.center_latlng.lat().degrees,
        "lon_deg": bs.center_latlng.lng().degrees,
        "p_floor_pa": float(atm.at_height(altitude_safety.MIN_ALTITUDE).pressure),
        "p_low_pa": float(atm.at_height(altitude_safety.MIN_ALTITUDE + altitude_safety.BUFFER).pressure),
        **({} if wind_field is None else {"noise": noise_record(wind_field)}),
    }


def run_episode(env, seed: int, agent, pipe, max_steps: int) -> dict:
    from balloon_learning_environment.env.balloon import altitude_safety
    from balloon_learning_environment.utils import units

    t_start = time.perf_counter()
    env.seed(seed)
    obs = env.reset()
    sim = env.get_simulator_state()
    bs, atm = sim.balloon_state, sim.atmosphere
    ctrl_s, act_ms = 0.0, []
    if pipe is not None:
        inp, out = pipe
        env_msg = {
            "seed": seed,
            "max_steps": max_steps,
            "step_s": 180.0,
            "radius_km": env.radius.kilometers,
            "forecast": forecast_message(sim.wind_field),
            "start_date_time": bs.date_time.isoformat(),
            "lat_deg": bs.center_latlng.lat().degrees,
            "lon_deg": bs.center_latlng.lng().degrees,
            "p_floor_pa": float(atm.at_height(altitude_safety.MIN_ALTITUDE).pressure),
            "p_low_pa": float(atm.at_height(altitude_safety.MIN_ALTITUDE + altitude_safety.BUFFER).pressure),
        }
        t0 = time.perf_counter()
        _send(out, {"op": "begin", "env": env_msg})
        _recv(inp)
        ctrl_s += time.perf_counter() - t0
    state = state_message(bs, 0, None, None)
    initial = initial_state(bs, atm, sim.wind_field)
    within = steps = 0
    total_reward, info, done = 0.0, {}, False
    actions = [0, 0, 0]
    reward = 0.0
    p_lo = p_hi = float(bs.pressure)
    soc_min = float(bs.battery_soc)
    paused = downs_paused = downs_flat = env_paused = 0  # safety layers' pauses (power, envelope); pumps that did not
    while steps < max_steps:
        t0 = time.perf_counter()
        if pipe is None:
            action = agent.begin(obs) if steps == 0 else agent.step(reward, obs)
        else:
            _send(pipe[1], {"op": "act", "state": state})
            action = _recv(pipe[0])["action"]
        dt_ctrl = time.perf_counter() - t0
        ctrl_s += dt_ctrl
        act_ms.append(1e3 * dt_ctrl)
        action = int(action)
        if action not in (0, 1, 2):
            raise SystemExit(f"romexp-ble worker: action {action!r} is not 0, 1 or 2")
        actions[action] += 1
        x0, y0 = bs.x.meters, bs.y.meters
        p0, t0s = float(bs.pressure), bs.time_elapsed.total_seconds()
        obs, reward, done, info = env.step(action)
        total_reward += reward
        bs = env.get_simulator_state().balloon_state
        dts = bs.time_elapsed.total_seconds() - t0s
        measured = {
            "u": (bs.x.meters - x0) / dts,
            "v": (bs.y.meters - y0) / dts,
            "x_km": x0 / 1000.0,
            "y_km": y0 / 1000.0,
            "pressure_pa": p0,
            "time_s": t0s,
        }
        within += units.relative_distance(bs.x, bs.y) <= env.radius
        steps += 1
        p_lo, p_hi = min(p_lo, float(bs.pressure)), max(p_hi, float(bs.pressure))
        soc_min = min(soc_min, float(bs.battery_soc))
        is_paused = bool(getattr(getattr(bs, "power_safety_layer", None), "navigation_is_paused", False))
        paused += is_paused
        env_paused += bool(getattr(getattr(bs, "envelope_safety_layer", None), "navigation_is_paused", False))
        downs_paused += is_paused and action == 0
        downs_flat += action == 0 and float(bs.pressure) - p0 < 1.0
        state = state_message(bs, steps, action, measured)
        if done:
            break
    result = {
        "seed": seed,
        "twr50": within / steps,
        "steps": steps,
        "final_dist_km": math.hypot(bs.x.kilometers, bs.y.kilometers),
        "cumulative_reward": total_reward,
        "out_of_power": bool(info.get("out_of_power", False)),
        "envelope_burst": bool(info.get("envelope_burst", False)),
        "zeropressure": bool(info.get("zeropressure", False)),
        "actions_down_stay_up": actions,
        "wall_s": time.perf_counter() - t_start,
        "controller_s": ctrl_s,
        "act_p50_ms": float(np.percentile(act_ms, 50)),
        "act_p95_ms": float(np.percentile(act_ms, 95)),
        "act_max_ms": float(np.max(act_ms)),
        "initial": initial,
        "p_min_pa": p_lo,
        "p_max_pa": p_hi,
        "battery_soc_min": soc_min,
        "paused_steps": paused,  # steps in which BLE's power safety layer paused navigation (no pumping)
        "downs_paused": downs_paused,  # down commands made while it was paused (flown as stay)
        "downs_without_rise": downs_flat,  # down commands after which the pressure rose by < 1 Pa
        "envelope_paused_steps": env_paused,  # steps its envelope safety layer allowed no pumping (superpressure)
    }
    if pipe is None:
        agent.end()
    else:
        _send(pipe[1], {"op": "end", "result": result})
        result["controller_stats"] = _recv(pipe[0]).get("stats", {})
    return result


def _noise_grid(component, xs, ys, ps, hours) -> np.ndarray:
    """BLE's ``NoisyWindComponent.get_noise`` on the grid (t, p, y, x): its harmonics' opensimplex
    values, weighted and scaled as BLE does, without BLE's per-call unit objects (1 ms a call)."""
    from balloon_learning_environment.env.simplex_wind_noise import NOISE_MAGNITUDE

    hs = component._harmonics
    tw = sum(h.weight for h in hs)
    scale = math.sqrt(tw / sum(h.weight**2 for h in hs)) / tw
    out = np.zeros((len(hours), len(ps), len(ys), len(xs)))
    for h in hs:
        o, n4 = h._offsets, h._simplex_generator.noise4d
        for it, t in enumerate(hours):
            for ip, p in enumerate(ps):
                for iy, y in enumerate(ys):
                    for ix, x in enumerate(xs):
                        out[it, ip, iy, ix] += h.weight * NOISE_MAGNITUDE * n4(
                            x / h.x_spacing + o.x, y / h.y_spacing + o.y, p / h.pressure_spacing + o.pressure,
                            t / h.time_spacing + o.time,
                        )  # fmt: skip
    return out * scale


def dump_episode(env, seed: int, folder: str) -> dict:
    """Write seed's forecast and truth in the strato layout (``forecast_S.nc``, ``truth_S.nc``): hourly
    on BLE's 21 x 21 forecast grid and 10 pressure levels, 0-48 h; the truth is BLE's own
    ``get_ground_truth`` (forecast + its simplex noise) at the nodes. These are data for romexp's own
    simulator (``romexp.sim.pressure_balloon``), the "historical" world of an episode; no controller
    ever receives them."""
    import datetime as dt
    import os

    import xarray as xr
    from balloon_learning_environment.utils import units

    env.seed(seed)
    env.reset()
    sim = env.get_simulator_state()
    gwf, bs = sim.wind_field, sim.balloon_state
    fs, g = gwf.field_shape, gwf._grid
    xs, ys, ps = (np.asarray(a, float) for a in g[:3])
    hours = np.arange(49, dtype=float)
    field = np.asarray(gwf.field, dtype=np.float64)  # (x, y, p, t9, 2): get_forecast at the nodes
    t9 = np.asarray(g[3], float)
    i = np.clip(np.searchsorted(t9, hours, side="right") - 1, 0, t9.size - 2)
    w = ((hours - t9[i]) / (t9[i + 1] - t9[i]))[None, None, None, :, None]
    fxy = field[:, :, :, i, :] * (1 - w) + field[:, :, :, i + 1, :] * w  # linear in time, as get_forecast
    fc = np.transpose(fxy, (3, 2, 1, 0, 4))  # (t, p, y, x, 2)
    err = np.stack(
        [_noise_grid(c, xs, ys, ps, hours) for c in (gwf._noise_model.noise_u, gwf._noise_model.noise_v)], -1
    )
    for x, y, p, h in ((xs[3], ys[5], ps[2], 7.0), (xs[17], ys[11], ps[8], 31.0)):  # the same as BLE's own call
        n = gwf._noise_model.get_wind_noise(units.Distance(km=x), units.Distance(km=y), p, dt.timedelta(hours=h))
        got = err[int(h), list(ps).index(p), list(ys).index(y), list(xs).index(x)]
        if not np.allclose(got, (n.u.meters_per_second, n.v.meters_per_second), atol=1e-6):
            raise SystemExit(f"romexp-ble --dump: the noise grid differs from BLE's get_wind_noise ({got})")
    tr = fc + err  # get_ground_truth = get_forecast + the noise model's value
    lat0, lon0 = bs.center_latlng.lat().degrees, bs.center_latlng.lng().degrees
    lat = lat0 + ys[::-1] / 111.32  # north to south, as ERA5 and the strato set
    lon = lon0 + xs / (111.32 * math.cos(math.radians(lat0)))
    start = bs.date_time.astimezone(dt.UTC).replace(tzinfo=None)
    times = np.array([np.datetime64(start + dt.timedelta(hours=float(h)), "ns") for h in hours])
    os.makedirs(folder, exist_ok=True)
    for kind, arr in (("forecast", fc), ("truth", tr)):
        arr = arr[:, :, ::-1]
        ds = xr.Dataset(
            {
                c: (
                    ("valid_time", "pressure_level", "latitude", "longitude"),
                    arr[..., i].astype(np.float32),
                    {"units": "m s**-1"},
                )
                for i, c in enumerate("uv")
            },
            coords={"valid_time": times, "pressure_level": ps / 100.0, "latitude": lat, "longitude": lon},
            attrs={
                "kind": kind,
                "episode_seed": seed,
                "source": "BLE 1.0.1 (romexp-ble --dump): GenerativeWindField get_forecast / get_ground_truth",
                "xy_limit_km": float(fs.latlng_displacement_km),
            },
        )
        ds.to_netcdf(os.path.join(folder, f"{kind}_{seed}.nc"))
    return {"seed": seed, "dumped": folder}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--agent", required=True, help="station_seeker, perciatelli44, random, or pipe")
    ap.add_argument("--seeds", required=True, help="comma-separated seeds")
    ap.add_argument("--features", choices=["perciatelli", "none"], default=None)
    ap.add_argument("--max-steps", type=int, default=MAX_STEPS)
    ap.add_argument("--dump", default=None, help="write each seed's forecast and truth (strato layout) here")
    a = ap.parse_args(argv)
    seeds = [int(s) for s in a.seeds.split(",") if s]
    proto_out = sys.stdout
    sys.stdout = sys.stderr  # BLE / TF / gin print to stdout: keep the protocol channel clean
    import_like_eval()
    if a.agent == "initial":  # only the episodes' starts (env.seed, env.reset), for romexp's own simulator
        env = make_env("none")
        for s in seeds:
            env.seed(s)
            env.reset()
            sim = env.get_simulator_state()
            _send(
                proto_out,
                {
                    "op": "result",
                    "result": {"seed": s, "initial": initial_state(sim.balloon_state, sim.atmosphere, sim.wind_field)},
                },
            )
        return
    if a.dump:
        env = make_env("none")
        for s in seeds:
            _send(proto_out, {"op": "result", "result": dump_episode(env, s, a.dump)})
        return
    pipe = (sys.stdin, proto_out) if a.agent == "pipe" else None
    features = a.features or ("none" if pipe is not None else "perciatelli")
    agent = None if pipe is not None else BLEAgent(a.agent)
    env = make_env(features)
    for s in seeds:
        r = run_episode(env, s, agent, pipe, a.max_steps)
        r["features"] = features
        _send(proto_out, {"op": "result", "result": r})


if __name__ == "__main__":
    main()
