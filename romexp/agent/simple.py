"""Floors for a three-action balloon (down, stay, up), in the BLE worker's controller protocol.

``StayController``: always stay (BLE's "hold" floor). ``GreedyLevelController``: a
StationSeeker-like rule on the forecast alone: every step, among the forecast's pressure levels
inside the band, take the one whose forecast wind at the balloon carries it most toward the
station (the largest component toward it, the wind's speed breaking ties near the station), and
command down / up toward that level (stay within ``deadband_pa`` of it).
"""

from __future__ import annotations

import numpy as np

from romexp.conventions import KM


class StayController:
    """Always stay."""

    def begin(self, env: dict) -> None:
        del env

    def act(self, state: dict) -> int:
        del state
        return 1


class GreedyLevelController:
    """Head for the forecast level that blows toward the station (module docstring)."""

    def __init__(self, deadband_pa: float = 150.0, p_top_pa: float = 6000.0):
        self.deadband, self.p_top = float(deadband_pa), float(p_top_pa)

    def begin(self, env: dict) -> None:
        from romexp.agent.pressure import forecast_from_grid
        from romexp.sim.pressure_balloon import FieldReader

        fc = env["forecast"]
        ds = forecast_from_grid(fc["u"], fc["v"], fc["x_km"], fc["y_km"], fc["pressure_pa"], fc["time_h"])
        self.read = FieldReader(ds)
        p = ds.pressure.values
        self.levels = p[(p >= self.p_top) & (p <= env["p_low_pa"])]

    def act(self, state: dict) -> int:
        x, y, p, t = state["x_km"] * KM, state["y_km"] * KM, state["pressure_pa"], state["time_s"]
        d = np.hypot(x, y)
        home = -np.array([x, y]) / d if d > 0 else np.zeros(2)
        winds = np.array([self.read(x, y, q, t) for q in self.levels])
        score = winds @ home - 0.01 * np.abs(self.levels - p) / 1000.0  # nearer levels win near-ties
        target = self.levels[int(np.argmax(score))]
        if target > p + self.deadband:
            return 0
        if target < p - self.deadband:
            return 2
        return 1
