"""romexp's own simulator of a three-action superpressure balloon, in BLE's terms.

The same episode as BLE's (``romexp.ble.worker``), with romexp's parts: the true wind is, by
default, the episode's truth file (the strato set: BLE's wind model and forecast error sampled
hourly on a 50-km grid and 10 pressure levels) read multilinearly in (t, p, y, x); or
(``ForecastPlusError``, ``romexp-ble --truth continuous``) the forecast file read so plus BLE's
simplex forecast error evaluated at the balloon's exact point (``romexp.sim.wind_error``), whose
structure in pressure (spacings down to 66 Pa) the 1000-Pa levels of the files cannot hold. The
balloon moves with the true wind at the start of each 3-min step (as BLE's); its pressure follows
the command at the rates of ``romexp.sim.sun.PressureRates`` (by pressure and sun, BLE's measured
medians) between its ceiling (drawn per episode from the measured ceilings, 5.6-6.2 kPa) and the
50,500-ft pressure (below 50,000 ft a safety rule forces up, as BLE's); what the controller measures
is the wind it drifted with over the previous step, exactly (or with ``noise_mps`` of Gaussian
noise). Starts as BLE's: 200 km x Beta(1.2, 2) from the station in a uniform direction, the pressure
uniform in [6.5 kPa, the 50,000-ft pressure], or a given start (e.g. the state BLE started the same
seed in).

``PumpSpread`` (``romexp-ble --pump-spread``): BLE's pump does not run at its median rate; its ratio
to the table is 0.6-2.7 (p10-p90), set by the ballonet's back-pressure, which the table cannot know
(``benchmarks/ble_rates_spread.py``). The option multiplies the pump rate by exp(b + w_k): b per
episode ~ N(0, sigma_episode^2), w an Ornstein-Uhlenbeck process in steps (stationary std
sigma_step, time constant tau_h), drawn from the seed; the controller's table stays the median.

Controllers follow the BLE worker's protocol (``begin(env)``, ``act(state) -> 0/1/2``), so the
same ``romexp.ble.controller.NavigatorController`` flies in both simulators.
"""

from __future__ import annotations

import datetime as dt
import math
import time
from pathlib import Path

import numpy as np
import xarray as xr
from scipy.signal import lfilter

from romexp.conventions import HOUR, KM, STRATO_KM_PER_DEGREE
from romexp.kernels.field import field_point
from romexp.sim.sun import PressureRates, solar_elevation_deg, unix_seconds
from romexp.sim.wind_error import SimplexWindError

KM_PER_DEG = STRATO_KM_PER_DEGREE  # the strato set's degree (its grid is 50 km in these units)
STEP_S = 180.0
MAX_STEPS = 960
P_FLOOR_PA = 11_500.0  # about 50,000 ft in the standard atmosphere
P_LOW_PA = 11_100.0  # about 50,500 ft


class PumpSpread:
    """The pump rate's factor on the table per step, exp(b + w_k) (module docstring). Defaults: BLE seeds
    1050-1059 (per-seed median log ratio std 0.31; within a seed robust std 0.21, heavy-tailed; a
    step's ratio predicts one 30 min later to 9 %, 1 h later to 18 %)."""

    def __init__(self, sigma_episode: float = 0.3, sigma_step: float = 0.25, tau_h: float = 1.0):
        for key, v in (("sigma_episode", sigma_episode), ("sigma_step", sigma_step), ("tau_h", tau_h)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) or v < 0:
                raise ValueError(f"pump_spread.{key}={v!r}: must be a non-negative number")
        if not tau_h > 0:
            raise ValueError(f"pump_spread.tau_h={tau_h!r}: must be a positive number (h)")
        self.sigma_episode, self.sigma_step, self.tau = float(sigma_episode), float(sigma_step), float(tau_h) * HOUR

    def factors(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """(n,) factors of n successive steps of STEP_S."""
        phi = math.exp(-STEP_S / self.tau)
        z = rng.standard_normal(n + 1)
        e = self.sigma_step * math.sqrt(1.0 - phi * phi) * z[1:]
        e[:1] = self.sigma_step * z[1:2]  # a stationary start
        w = lfilter([1.0], [1.0, -phi], e)  # the AR(1) w_k = phi w_{k-1} + e_k
        return np.exp(self.sigma_episode * z[0] + w)


def strato_episode(folder: str | Path, k: int) -> dict:
    """Episode k (0-based, by date) of a strato-layout folder: forecast and truth as
    ``romexp.agent.pressure.forecast_from_grid`` Datasets (x, y in the file's own km from its centre;
    a file that ends before 48 h, as the shared set's at 47 h, is held at its last field to 48 h).
    The files' dates and places are labels; BLE's episode of the seed starts elsewhere and at
    another time (``romexp-ble --starts`` gives the simulator BLE's start, time and place)."""
    folder = Path(folder)
    dates = sorted(p.name[len("truth_") : -3] for p in folder.glob("truth_*.nc"))
    if not 0 <= k < len(dates):
        raise ValueError(f"episode {k}: {folder} has episodes 0-{len(dates) - 1}")
    out: dict = {}
    for kind in ("forecast", "truth"):
        with xr.open_dataset(folder / f"{kind}_{dates[k]}.nc") as ds:
            lat, lon = ds.latitude.values.astype(float), ds.longitude.values.astype(float)
            lat0, lon0 = float(lat[lat.size // 2]), float(lon[lon.size // 2])
            order = np.argsort(lat)  # south to north
            u = ds.u.values.astype(float)[:, :, order, :]
            v = ds.v.values.astype(float)[:, :, order, :]
            t = ((ds.valid_time.values - ds.valid_time.values[0]) / np.timedelta64(1, "s")).astype(float)
            coords = {
                "time": t.astype(float),
                "pressure": ds.pressure_level.values.astype(float) * 100.0,
                "y": (lat[order] - lat0) * KM_PER_DEG * KM,
                "x": (lon - lon0) * KM_PER_DEG * math.cos(math.radians(lat0)) * KM,
            }
            if t[-1] < MAX_STEPS * STEP_S:  # the shared files end at 47 h: the last hour holds the 47-h field
                t = np.append(t, MAX_STEPS * STEP_S)
                u, v = np.concatenate([u, u[-1:]]), np.concatenate([v, v[-1:]])
                coords["time"] = t
            dims = ("time", "pressure", "y", "x")
            out[kind] = xr.Dataset({"u": (dims, u), "v": (dims, v)}, coords=coords)
            out["start"] = dt.datetime.fromtimestamp(float(unix_seconds(ds.valid_time.values[:1])[0]), dt.UTC)
            out["lat_deg"], out["lon_deg"] = lat0, lon0
            out["seed"] = int(ds.attrs.get("episode_seed", -1))
    return out


class FieldReader:
    """Multilinear reads of a (time, pressure, y, x) u/v Dataset, clamped at its faces (as BLE clips)."""

    def __init__(self, ds: xr.Dataset):
        self.F = np.ascontiguousarray(np.stack([ds.u.values, ds.v.values], axis=-1), dtype=float)
        self.axes = tuple(np.ascontiguousarray(ds[c].values, dtype=float) for c in ("time", "pressure", "y", "x"))

    def __call__(self, x: float, y: float, p: float, t: float) -> np.ndarray:
        return field_point(self.F, *self.axes, float(t), float(p), float(y), float(x))


class ForecastPlusError:
    """The true wind as BLE makes it: the forecast (read as ``FieldReader`` does, clamped at the grid's
    faces as BLE clips) plus the forecast error at the exact point (not clamped, as BLE's noise)."""

    def __init__(self, forecast: xr.Dataset, error: SimplexWindError):
        self.forecast = FieldReader(forecast)
        self.error = error

    def __call__(self, x: float, y: float, p: float, t: float) -> np.ndarray:
        return self.forecast(x, y, p, t) + self.error.at(x / KM, y / KM, p, t / HOUR)

    def grid(self, forecast: xr.Dataset, pressures_pa: np.ndarray) -> xr.Dataset:
        """The true wind on the forecast's x, y, time nodes and the given pressures: the data a planner
        gets for the truth ceiling (read at the nodes, then multilinearly between them)."""
        xs, ys, ts = (np.asarray(forecast[c].values, float) for c in ("x", "y", "time"))
        ps = np.asarray(pressures_pa, float)
        lo, hi = float(forecast.pressure.min()), float(forecast.pressure.max())
        fc = forecast.interp(pressure=np.clip(ps, lo, hi)).assign_coords(pressure=ps)  # clamped, as FieldReader
        fc = fc.transpose("time", "pressure", "y", "x")
        err = self.error.grid(xs / KM, ys / KM, ps, ts / HOUR)
        dims = ("time", "pressure", "y", "x")
        coords = {"time": ts, "pressure": ps, "y": ys, "x": xs}
        return xr.Dataset(
            {"u": (dims, fc.u.values + err[..., 0]), "v": (dims, fc.v.values + err[..., 1])}, coords=coords
        )


def ble_like_start(rng: np.random.Generator, p_floor_pa: float = P_FLOOR_PA) -> tuple[float, float, float]:
    """(x km, y km, p Pa) drawn as BLE's arena does (module docstring)."""
    r = 200.0 * rng.beta(1.2, 2.0)
    th = rng.uniform(0.0, 2 * np.pi)
    return r * math.cos(th), r * math.sin(th), float(rng.uniform(6500.0, p_floor_pa))


def run_episode(
    controller,
    episode: dict,
    start: tuple[float, float, float],
    ceiling_pa: float,
    rates: PressureRates | None = None,
    start_date_time: dt.datetime | None = None,
    noise_mps: float = 0.0,
    seed: int = 0,
    max_steps: int = MAX_STEPS,
    p_floor_pa: float = P_FLOOR_PA,
    p_low_pa: float = P_LOW_PA,
    truth=None,
    pump_spread: PumpSpread | None = None,
) -> dict:
    """One episode of the controller in the episode's true wind (``truth(x m, y m, p Pa, t s)`` -> (u, v)
    m/s; default the truth file read multilinearly); the BLE worker's result fields. ``pump_spread``:
    the pump's factor per step (its own stream of the seed, so the rest of the episode is unchanged)."""
    rates = rates if rates is not None else PressureRates()
    truth = truth if truth is not None else FieldReader(episode["truth"])
    fc = episode["forecast"]
    when = start_date_time or episode["start"]
    t_unix0 = float(unix_seconds(when))
    rng = np.random.default_rng(seed)
    pump = (
        np.ones(max_steps) if pump_spread is None else pump_spread.factors(np.random.default_rng([seed, 1]), max_steps)
    )
    env = {
        "seed": seed,
        "max_steps": max_steps,
        "step_s": STEP_S,
        "radius_km": 50.0,
        "forecast": {
            "x_km": (fc.x.values / KM).tolist(),
            "y_km": (fc.y.values / KM).tolist(),
            "pressure_pa": fc.pressure.values.tolist(),
            "time_h": (fc.time.values / HOUR).tolist(),
            "u": np.transpose(fc.u.values, (3, 2, 1, 0)),
            "v": np.transpose(fc.v.values, (3, 2, 1, 0)),
        },
        "start_date_time": when.isoformat(),
        "lat_deg": episode["lat_deg"],
        "lon_deg": episode["lon_deg"],
        "p_floor_pa": p_floor_pa,
        "p_low_pa": p_low_pa,
    }
    tic = time.perf_counter()
    ctrl = 0.0
    controller.begin(env)
    ctrl += time.perf_counter() - tic
    x, y, p = (float(start[0]) * KM, float(start[1]) * KM, float(start[2]))
    t, within, measured, act_ms = 0.0, 0, None, []
    actions = [0, 0, 0]
    p_lo = p_hi = p
    for step in range(max_steps):
        state = {
            "step": step,
            "x_km": x / KM,
            "y_km": y / KM,
            "pressure_pa": p,
            "time_s": t,
            "date_time": (when + dt.timedelta(seconds=t)).isoformat(),
            "measured": measured,
        }
        t0 = time.perf_counter()
        a = int(controller.act(state))
        act_ms.append(1e3 * (time.perf_counter() - t0))
        actions[a] += 1
        if p > p_floor_pa:
            a = 2  # the safety layer: below 50,000 ft, up
        elif a == 0 and p >= p_low_pa:
            a = 1
        w = truth(x, y, p, t)
        el = float(solar_elevation_deg(episode["lat_deg"], episode["lon_deg"], t_unix0 + t))
        up, down = (float(r[0]) for r in rates.rates(np.array([p]), el))
        p_new = p + down * pump[step] * STEP_S if a == 0 else max(p - up * STEP_S, min(p, ceiling_pa)) if a == 2 else p
        meas_w = w + (rng.normal(0.0, noise_mps, 2) if noise_mps > 0 else 0.0)
        measured = {
            "u": float(meas_w[0]),
            "v": float(meas_w[1]),
            "x_km": x / KM,
            "y_km": y / KM,
            "pressure_pa": p,
            "time_s": t,
        }
        x, y, p, t = x + w[0] * STEP_S, y + w[1] * STEP_S, p_new, t + STEP_S
        p_lo, p_hi = min(p_lo, p), max(p_hi, p)
        within += math.hypot(x, y) <= 50.0 * KM
    ctrl += sum(act_ms) / 1e3
    result = {
        "seed": seed,
        "twr50": within / max_steps,
        "steps": max_steps,
        "final_dist_km": math.hypot(x, y) / KM,
        "actions_down_stay_up": actions,
        "p_min_pa": p_lo,
        "p_max_pa": p_hi,
        "final_pressure_pa": p,
        "controller_s": ctrl,
        "act_p50_ms": float(np.percentile(act_ms, 50)),
        "act_p95_ms": float(np.percentile(act_ms, 95)),
        "wall_s": time.perf_counter() - tic,
    }
    if hasattr(controller, "stats"):
        result["controller_stats"] = controller.stats()
    return result
