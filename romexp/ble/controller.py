"""romexp's side of a BLE episode: a navigator answering ``romexp/ble/worker.py``'s messages.

``NavigatorController(navigator)`` turns the worker's ``begin`` message (the episode's forecast
grid, the station's place, the start time, the altitude floor) into ``navigator.reset`` and each
``act`` message (GPS position, pressure, time, and the drift measured over the previous step)
into ``navigator.observe`` + ``navigator.act``. ``TruthNavigatorController`` is the ceiling: the same
navigator planning on the episode's true wind instead of its forecast. The measurement is assimilated where and when it
was taken (the start of the previous step), not at the balloon's new position. BLE's pressure
floor: below 50,000 ft its safety layer forces up and below 50,500 ft a down command is turned
into stay, so the navigator's band ends at the 50,500-ft pressure.
"""

from __future__ import annotations

import datetime as dt
import time

import numpy as np

from romexp.agent.pressure import forecast_from_grid
from romexp.conventions import HOUR, KM
from romexp.interfaces import ThreeActionNavigator
from romexp.sim.pressure_balloon import ForecastPlusError
from romexp.sim.wind_error import SimplexWindError


class NavigatorController:
    """Drives a ``ThreeActionNavigator`` (``PressureNavigator``, ``DutyCycleNavigator``) from the BLE
    worker's messages (module docstring)."""

    def __init__(self, navigator: ThreeActionNavigator):
        self.nav = navigator

    def begin(self, env: dict) -> None:
        fc = env["forecast"]
        ds = forecast_from_grid(fc["u"], fc["v"], fc["x_km"], fc["y_km"], fc["pressure_pa"], fc["time_h"])
        self.act_s: list[float] = []
        self.nav.reset(
            ds,
            lat_deg=env["lat_deg"],
            lon_deg=env["lon_deg"],
            start=dt.datetime.fromisoformat(env["start_date_time"]),
            duration_s=env["max_steps"] * env["step_s"],
            p_floor_pa=env["p_low_pa"],
        )

    def act(self, state: dict) -> int:
        tic = time.perf_counter()
        m = state.get("measured")
        if m is not None and np.isfinite(m["u"]) and np.isfinite(m["v"]):
            self.nav.observe(m["time_s"], (m["x_km"] * KM, m["y_km"] * KM, m["pressure_pa"]), (m["u"], m["v"]))
        cmd = self.nav.act(state["time_s"], (state["x_km"] * KM, state["y_km"] * KM, state["pressure_pa"]))
        self.act_s.append(time.perf_counter() - tic)
        return int(cmd.action)

    def stats(self) -> dict:
        a = np.asarray(self.act_s) * 1e3
        return {
            "reset_s": float(self.nav.reset_time_s_),
            "replans": int(self.nav.n_replans_),
            "nav_act_p50_ms": float(np.percentile(a, 50)) if a.size else float("nan"),
            "nav_act_p95_ms": float(np.percentile(a, 95)) if a.size else float("nan"),
            "nav_total_s": float(self.nav.reset_time_s_ + a.sum() / 1e3),
            "ceiling_pa": float(self.nav.ceiling),
            **({"failed_plans": int(self.nav.n_failed_)} if hasattr(self.nav, "n_failed_") else {}),
        }


class TruthNavigatorController(NavigatorController):
    """The ceiling: the navigator, without correction, planning on the true wind (the episode's
    forecast plus its forecast error ``errors[seed]``, BLE's draws for the seed) on the forecast's x, y
    nodes, hourly, at ``pressures_pa``. It needs what no real balloon has: the error's draws, which
    ``romexp-ble`` reads from a starts file (``worker.py --agent initial``), never from the episode."""

    def __init__(self, navigator: ThreeActionNavigator, errors: dict[int, SimplexWindError], pressures_pa):
        navigator.correction = None
        super().__init__(navigator)
        self.errors = errors
        self.pressures_pa = np.asarray(pressures_pa, float)

    def begin(self, env: dict) -> None:
        fc = env["forecast"]
        ds = forecast_from_grid(fc["u"], fc["v"], fc["x_km"], fc["y_km"], fc["pressure_pa"], fc["time_h"])
        hours = np.arange(0.0, float(np.max(fc["time_h"])) + 1e-9, 1.0)
        ds = ds.interp(time=hours * HOUR)  # linear in time between the forecast's slices, as BLE reads it
        g = ForecastPlusError(ds, self.errors[int(env["seed"])]).grid(ds, self.pressures_pa)
        truth = {
            **fc,
            "pressure_pa": g.pressure.values.tolist(),
            "time_h": (g.time.values / HOUR).tolist(),
            "u": np.transpose(g.u.values, (3, 2, 1, 0)),
            "v": np.transpose(g.v.values, (3, 2, 1, 0)),
        }
        super().begin({**env, "forecast": truth})
