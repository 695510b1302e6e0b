"""Write more strato episodes (forecast/truth pairs) from the Balloon Learning Environment's wind model.

The shared set (``../shared/data/strato``, 20 episodes) was made from BLE 1.0.1 (its README): the
forecast is BLE's VAE wind field ("offlineskies22": 21 x 21 x 10 levels x 9 six-hourly slices over
+-500 km, 50-140 hPa, 48 h), linear in time between the slices; the truth is that forecast plus BLE's
simplex-noise forecast error, both sampled hourly on the grid. This script follows that recipe for
other seeds, so that navigation results can be averaged over more independent episodes than the 20
shared ones (two cores run about 40 closed-loop episodes of one configuration in 20-25 min).

What is and is not the same as the shared set:
- the recipe is BLE's own code (its decoder weights, its noise harmonics, its key chain from
  ``BalloonEnv.reset(seed)``; only the noise is evaluated on arrays, by opensimplex 0.4's
  ``noise4array``, which gives BLE's opensimplex-0.3 ``noise4d`` values exactly);
- the draws are not bit-for-bit those of the shared set for the same seed: rebuilding seed 1000 does
  not give episode 0 (a current JAX draws other numbers from the same keys than the 2022 JAX the set
  was made with), so episode k >= 20 is a new draw of seed 1000 + k, not a copy;
- ``compare`` (numpy + xarray only, runs in romexp's venv) prints the statistics that matter for
  navigation side by side (forecast speed and spread, error rms, its lag correlations in time, between
  levels, along longitude and latitude for u and v, the forecast's horizontal correlation): the
  generated episodes must match the shared ones within their standard errors, which checks the axis
  orientation (the error is anisotropic), the level order and the time interpolation.

It needs BLE and JAX, which romexp does not depend on; run it in a venv of its own:

    python3 -m venv /tmp/blevenv
    /tmp/blevenv/bin/pip install jax jaxlib flax 'opensimplex==0.4.5.1' numba gin-config xarray netcdf4 scipy
    /tmp/blevenv/bin/pip install --no-deps balloon-learning-environment==1.0.1
    /tmp/blevenv/bin/python benchmarks/strato_episodes.py --episodes 20-59 --out /work/strato_more --link-shared
    .venv/bin/python benchmarks/strato_episodes.py compare ../shared/data/strato /work/strato_more --from 20240301

Then ``ROMEXP_STRATO_DIR=/work/strato_more python benchmarks/navigation.py --episodes 20-59``.
Never BLE's evaluation seeds 0-99: episode k is seed 1000 + k, as in the shared set (k >= 20 here). Dates
continue the shared set's: episode k starts 2024-01-01 + 3k days (k = 20 is 2024-03-01).
"""

from __future__ import annotations

import argparse
import datetime as dt
import math
import sys
import types
from pathlib import Path

import numpy as np

SEED0 = 1000
DATE0 = dt.datetime(2024, 1, 1)
DAYS_APART = 3
HOURS = 48
FIRST_NEW = 20  # episodes 0-19 are the shared set's; new draws of their seeds would not be those episodes


def _ble():
    """Import BLE's wind model without TensorFlow or Gym (only its RL agent and its Gym registration,
    run at import, need them): both are stand-ins here, never called by the wind model."""
    sys.modules.setdefault("tensorflow", types.ModuleType("tensorflow"))
    if "gym" not in sys.modules:
        registration = types.ModuleType("gym.envs.registration")
        registration.registry = types.SimpleNamespace(env_specs={"BalloonLearningEnvironment-v0": None})
        sys.modules["gym"] = types.ModuleType("gym")
        sys.modules["gym.envs"] = types.ModuleType("gym.envs")
        sys.modules["gym.envs.registration"] = registration
        sys.modules["gym.envs"].registration = registration
    import jax

    # BLE 1.0.1 ran on JAX < 0.5, whose threefry split was not "partitionable"; keep its random draws.
    jax.config.update("jax_threefry_partitionable", False)
    import importlib.util

    # vae.Decoder (a flax dataclass) has an instance of the plain dataclass FieldShape as a default;
    # Python >= 3.11 refuses unhashable defaults, so load vae.py with FieldShape frozen (it is read-only).
    spec = importlib.util.find_spec("balloon_learning_environment.generative.vae")
    src = Path(spec.origin).read_text()
    src = src.replace(
        "@dataclasses.dataclass\nclass FieldShape", "@dataclasses.dataclass(frozen=True)\nclass FieldShape"
    )
    vae = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = vae
    exec(compile(src, spec.origin, "exec"), vae.__dict__)
    import balloon_learning_environment.models as models_pkg
    from balloon_learning_environment.env import wind_field as ble_wind

    return jax, ble_wind, vae, Path(models_pkg.__file__).parent / "offlineskies22_decoder.msgpack"


def keys_for_seed(jax, seed: int):
    """BLE's key chain from ``BalloonEnv.reset(seed)`` to the wind field: (noise key, forecast key).

    env.reset: rng = PRNGKey(seed); rng, arena_rng = split(rng); arena.reset(arena_rng):
    rng, atmosphere_key, time_key = split(rng, 3); rng, wind_key = split(rng); wind_field.reset(wind_key):
    noise_key, forecast_key = split(wind_key)."""
    _, rng = jax.random.split(jax.random.PRNGKey(seed))  # the arena's key
    rng, _atm, _time = jax.random.split(rng, 3)
    rng, wind_key = jax.random.split(rng, 2)
    noise_key, forecast_key = jax.random.split(wind_key, num=2)
    return noise_key, forecast_key


def episode_fields(k: int, ctx) -> tuple[np.ndarray, np.ndarray]:
    """Forecast and truth of episode k: arrays (hour 48, level 10 [50..140 hPa], y 21 [north to south],
    x 21 [west to east], component 2 [u, v]) in m/s.

    BLE's x is the eastward offset from the station ("along the latitude parallel"), y the northward one;
    the file's latitude runs north to south, as ERA5's does."""
    jax, ble_wind, vae, weights = ctx
    import flax

    noise_key, forecast_key = keys_for_seed(jax, SEED0 + k)
    params = flax.serialization.msgpack_restore(weights.read_bytes())
    latents = jax.random.normal(forecast_key, shape=(64,))
    field = np.array(vae.Decoder().apply(params, latents), dtype=np.float64)  # (x, y, p, t9, 2)
    shape = vae.FieldShape()
    t9 = np.array(shape.time_grid_points(), dtype=float)
    hours = np.arange(HOURS, dtype=float)
    idx = np.clip(np.searchsorted(t9, hours, side="right") - 1, 0, len(t9) - 2)
    w = ((hours - t9[idx]) / (t9[idx + 1] - t9[idx]))[None, None, None, :, None]
    fc = field[:, :, :, idx, :] * (1 - w) + field[:, :, :, idx + 1, :] * w  # linear between slices
    fc = np.transpose(fc, (3, 2, 1, 0, 4))[:, :, ::-1, :, :]  # (t, p, y north->south, x, 2)

    noise = ble_wind.SimplexWindNoise()
    noise.reset_wind_noise(noise_key, None)
    xs = np.array(shape.latlng_grid_points(), dtype=float)
    ps = np.array(shape.pressure_grid_points(), dtype=float)
    ys = xs  # y grid = x grid, ascending (south to north)
    err = np.stack([_component_noise(comp, xs, ys, ps, hours) for comp in (noise.noise_u, noise.noise_v)], -1)
    return fc, fc + err[:, :, ::-1, :, :]


def _component_noise(comp, x_km, y_km, p_pa, t_h) -> np.ndarray:
    """BLE's ``NoisyWindComponent.get_noise`` on a grid: the weighted sum of its simplex harmonics, scaled
    to unit-weight variance; (t, p, y, x). BLE evaluates one point per call (``noise4d`` of opensimplex
    0.3); opensimplex 0.4's ``noise4array`` is the same noise (equal values for equal seeds) on arrays."""
    from balloon_learning_environment.env.simplex_wind_noise import NOISE_MAGNITUDE

    total = 0.0
    tw = tw2 = 0.0
    for h in comp._harmonics:
        o = h._offsets
        n = NOISE_MAGNITUDE * h._simplex_generator.noise4array(
            x_km / h.x_spacing + o.x,
            y_km / h.y_spacing + o.y,
            p_pa / h.pressure_spacing + o.pressure,
            t_h / h.time_spacing + o.time,
        )  # (w = t, z = p, y, x)
        total = total + n * h.weight
        tw += h.weight
        tw2 += h.weight**2
    return total / tw * math.sqrt(tw / tw2)


def write_episode(k: int, out: Path, template: Path, ctx) -> None:
    """Write ``forecast_YYYYMMDD.nc`` and ``truth_YYYYMMDD.nc`` of episode k in the shared files' layout
    (a shared file is the template: coordinates, geopotential, attributes, encoding)."""
    import xarray as xr

    fc, tr = episode_fields(k, ctx)
    date = DATE0 + dt.timedelta(days=DAYS_APART * k)
    times = np.array([np.datetime64(date + dt.timedelta(hours=h), "ns") for h in range(HOURS)])
    for kind, arr in (("forecast", fc), ("truth", tr)):
        tpl = xr.open_dataset(template / f"{kind}_{template_date(template)}.nc")
        ds = tpl.load().assign_coords(valid_time=times)
        ds["u"] = (ds.u.dims, np.round(arr[..., 0], 2).astype(np.float32), tpl.u.attrs)
        ds["v"] = (ds.v.dims, np.round(arr[..., 1], 2).astype(np.float32), tpl.v.attrs)
        ds.attrs["episode_seed"] = SEED0 + k
        ds.attrs["history"] = "benchmarks/strato_episodes.py (romexp): BLE 1.0.1 recipe of the shared set, new seed"
        enc = {n: {"zlib": True, "complevel": 6, "dtype": "float32"} for n in ("u", "v", "z")}
        ds.to_netcdf(out / f"{kind}_{date:%Y%m%d}.nc", encoding=enc)
        tpl.close()


def template_date(folder: Path) -> str:
    return sorted(p.name[len("truth_") : -3] for p in folder.glob("truth_*.nc"))[0]


def parse_range(spec: str) -> list[int]:
    """Episode numbers of ``--episodes`` (navigation.py's parser), new ones only (k >= 20)."""
    from navigation import parse_episodes

    return parse_episodes(spec, FIRST_NEW, "episodes 0-19 are the shared set's; generate 20 and above")


def episode_stats(truth_file: Path) -> dict[str, float]:
    """Statistics of one episode that a navigator depends on (file axes: time, level, lat, lon)."""
    import xarray as xr

    with (
        xr.open_dataset(truth_file) as t,
        xr.open_dataset(truth_file.with_name("forecast_" + truth_file.name[6:])) as f,
    ):
        fu, fv = f.u.values.astype(float), f.v.values.astype(float)
        eu, ev = t.u.values - fu, t.v.values - fv

    def corr(a, axis, lag):
        n = a.shape[axis]
        x = np.take(a, range(n - lag), axis=axis).ravel()
        y = np.take(a, range(lag, n), axis=axis).ravel()
        return float(np.corrcoef(x, y)[0, 1])

    du = fu - fu.mean(axis=(2, 3), keepdims=True)  # the forecast's horizontal anomaly
    return {
        "forecast speed (m/s)": float(np.hypot(fu, fv).mean()),
        "forecast u std (m/s)": float(fu.std()),
        "error rms (m/s)": float(np.sqrt((eu**2 + ev**2).mean() / 2)),
        "u error corr, 1 h": corr(eu, 0, 1),
        "u error corr, 6 h": corr(eu, 0, 6),
        "u error corr, next level": corr(eu, 1, 1),
        "u error corr, 100 km E": corr(eu, 3, 2),
        "u error corr, 100 km N": corr(eu, 2, 2),
        "v error corr, 100 km E": corr(ev, 3, 2),
        "v error corr, 100 km N": corr(ev, 2, 2),
        "forecast u anomaly corr, 100 km E": corr(du, 3, 2),
        "forecast u anomaly corr, 100 km N": corr(du, 2, 2),
    }


def compare(a: Path, b: Path, b_from: str = "", a_to: str = "") -> str:
    """Markdown table: mean +- SEM over episodes of each statistic, folder a (up to date a_to) vs folder
    b (from date b_from on)."""
    cols = []
    for folder, keep in ((a, lambda d: not a_to or d <= a_to), (b, lambda d: d >= b_from)):
        files = [p for p in sorted(folder.glob("truth_*.nc")) if keep(p.name[6:14])]
        if not files:
            raise SystemExit(f"{folder}: no truth_YYYYMMDD.nc episodes (after the date filter)")
        stats = [episode_stats(p) for p in files]
        cols.append(
            {
                k: (np.mean([s[k] for s in stats]), np.std([s[k] for s in stats], ddof=1) / np.sqrt(len(stats)))
                for k in stats[0]
            }
            | {"n": len(stats)}
        )
    lines = [f"| statistic | {a} (n={cols[0]['n']}) | {b} (n={cols[1]['n']}) |", "|---|---|---|"]
    for k in cols[0]:
        if k != "n":
            lines.append(
                f"| {k} | {cols[0][k][0]:.3f} ± {cols[0][k][1]:.3f} | {cols[1][k][0]:.3f} ± {cols[1][k][1]:.3f} |"
            )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["compare"]:
        cp = argparse.ArgumentParser(prog="strato_episodes.py compare", description=compare.__doc__)
        cp.add_argument("a", type=Path)
        cp.add_argument("b", type=Path)
        cp.add_argument("--from", dest="b_from", default="", help="only b's episodes from this date, YYYYMMDD")
        cp.add_argument("--to", dest="a_to", default="", help="only a's episodes up to this date, YYYYMMDD")
        c = cp.parse_args(argv[1:])
        print(compare(c.a, c.b, c.b_from, c.a_to))
        return
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--episodes", default="20-59", help="episode numbers k >= 20 (seed 1000 + k), e.g. 20-59")
    ap.add_argument("--out", type=Path, default=Path("/tmp/strato_more"))
    ap.add_argument("--shared", type=Path, default=Path("/work/shared/data/strato"), help="the shared set (template)")
    ap.add_argument("--link-shared", action="store_true", help="also link the shared episodes into --out")
    a = ap.parse_args(argv)
    if not (a.shared / "README.md").exists():
        raise SystemExit(f"--shared {a.shared}: not the strato set (no README.md); point it at ../shared/data/strato")
    a.out.mkdir(parents=True, exist_ok=True)
    if a.link_shared:
        for p in a.shared.iterdir():
            if not (a.out / p.name).exists():
                (a.out / p.name).symlink_to(p.resolve())
    episodes = parse_range(a.episodes)  # bad input fails before BLE and JAX are loaded
    ctx = _ble()
    for k in episodes:
        date = DATE0 + dt.timedelta(days=DAYS_APART * k)
        if (a.out / f"truth_{date:%Y%m%d}.nc").exists():
            continue
        write_episode(k, a.out, a.shared, ctx)
        print(f"episode {k} (seed {SEED0 + k}, {date:%Y-%m-%d}) written", flush=True)


if __name__ == "__main__":
    main()
