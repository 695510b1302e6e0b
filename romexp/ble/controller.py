"""romexp's side of a BLE episode: a navigator answering ``romexp/ble/worker.py``'s messages.

``NavigatorController(navigator)`` turns the worker's ``begin`` message (the episode's forecast
grid, the station's place, the start time, the altitude floor) into ``navigator.reset`` and each
``act`` message (GPS position, pressure, time, and the drift measured over the previous step)
into ``navigator.observe`` + ``navigator.act``. The measurement is assimilated where and when it
was taken (the start of the previous step), not at the balloon's new position. BLE's pressure
floor: below 50,000 ft its safety layer forces up and below 50,500 ft a down command is turned
into stay, so the navigator's band ends at the 50,500-ft pressure.
"""

from __future__ import annotations

import datetime as dt
import time

import numpy as np

from romexp.agent.pressure import PressureNavigator, forecast_from_grid
from romexp.conventions import KM


class NavigatorController:
    """Drives a ``PressureNavigator`` from the BLE worker's messages (module docstring)."""

    def __init__(self, navigator: PressureNavigator):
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
        }
