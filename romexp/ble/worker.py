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
    initial = {
        **{k: state[k] for k in ("x_km", "y_km", "pressure_pa", "battery_soc", "date_time")},
        "lat_deg": bs.center_latlng.lat().degrees,
        "lon_deg": bs.center_latlng.lng().degrees,
        "p_floor_pa": float(atm.at_height(altitude_safety.MIN_ALTITUDE).pressure),
        "p_low_pa": float(atm.at_height(altitude_safety.MIN_ALTITUDE + altitude_safety.BUFFER).pressure),
    }
    within = steps = 0
    total_reward, info, done = 0.0, {}, False
    actions = [0, 0, 0]
    reward = 0.0
    p_lo = p_hi = float(bs.pressure)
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
    }
    if pipe is None:
        agent.end()
    else:
        _send(pipe[1], {"op": "end", "result": result})
        result["controller_stats"] = _recv(pipe[0]).get("stats", {})
    return result


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--agent", required=True, help="station_seeker, perciatelli44, random, or pipe")
    ap.add_argument("--seeds", required=True, help="comma-separated seeds")
    ap.add_argument("--features", choices=["perciatelli", "none"], default=None)
    ap.add_argument("--max-steps", type=int, default=MAX_STEPS)
    a = ap.parse_args(argv)
    seeds = [int(s) for s in a.seeds.split(",") if s]
    proto_out = sys.stdout
    sys.stdout = sys.stderr  # BLE / TF / gin print to stdout: keep the protocol channel clean
    import_like_eval()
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
