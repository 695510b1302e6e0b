"""The station-keeping scenario: times, start, target, bounds, sensors (config units -> SI).

Horizontal positions are (x, y) in km in the data's frame (x east, y north, origin at the
domain centre for built-in and ERA5 data); altitudes in km. ``None`` altitude bounds mean the
data's altitude range. ``start_km=None`` starts at (-0.3 hx, +0.2 hy) from the domain centre,
hx and hy the data's horizontal half-widths (so it scales with the box). ``advect_vertical``: whether
the true vertical wind moves the agent
(default False: an altitude-controlled balloon holds its commanded altitude, so only u_z
changes z). ``sensors_km``: explicit fixed sensor positions [[x, y, alt], ...] in km;
when ``None``, ``n_sensors`` are laid out deterministically: one at the domain centre and
the rest on a ring at half the horizontal half-extent, altitudes evenly spread over the bounds.
``start_random_km``: when set, the start is drawn uniformly in the disc of that radius (km)
around the target (r = R sqrt(U1), theta = 2 pi U2) from ``start_seed`` (its own random stream,
so the same seed gives the same start for every planner and estimator); ``start_km`` must then
be null. ``actuator`` (``romexp.sim.actuator``): what vertical speeds the agent can apply; ``None``
means ``Symmetric(u_max_mps)``, the paper's |u| <= u_max. A symmetric actuator must agree with
``u_max_mps`` (the yaml interpolates it); with any other actuator ``u_max_mps`` is unused and
``u_max`` (the planners' normaliser of u, and the metrics') is the actuator's largest speed.
An actuator that is not defined over the altitude band is refused: at construction when both
``alt_min_km`` and ``alt_max_km`` are given, else by ``altitude_bounds`` (first called by
``check_domain`` right after the data are loaded).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from romexp.conventions import KM, MINUTE
from romexp.data.grid import Grid
from romexp.errors import ScenarioError
from romexp.sim.actuator import Symmetric


@dataclass
class Scenario:
    duration_h: float = 24.0
    dt_min: float = 10.0
    radius_km: float = 50.0
    u_max_mps: float = 1.0
    start_km: tuple[float, float] | None = None
    start_alt_km: float = 22.0
    start_random_km: float | None = None
    start_seed: int = 0
    target_km: tuple[float, float] = (0.0, 0.0)
    alt_min_km: float | None = None
    alt_max_km: float | None = None
    n_sensors: int = 7
    sensors_km: list | None = None
    agent_is_sensor: bool = True
    noise_mps: float = 0.5
    substeps: int = 2
    advect_vertical: bool = False
    actuator: Any = None

    def __post_init__(self) -> None:
        def need(cond: bool, key: str, allowed: str) -> None:
            if not cond:
                raise ScenarioError(f"scenario.{key}={getattr(self, key)!r}: {allowed}")

        for key in ("duration_h", "dt_min", "radius_km", "u_max_mps"):
            v = getattr(self, key)
            need(
                isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v) and v > 0,
                key,
                "must be a positive number",
            )
        need(self.noise_mps >= 0, "noise_mps", "must be >= 0")
        need(isinstance(self.n_sensors, int) and self.n_sensors >= 0, "n_sensors", "must be an integer >= 0")
        need(isinstance(self.substeps, int) and self.substeps >= 1, "substeps", "must be an integer >= 1")
        need(self.start_km is None or len(self.start_km) == 2, "start_km", "must be [x_km, y_km] or None")
        need(len(self.target_km) == 2, "target_km", "must be [x_km, y_km]")
        if self.start_random_km is not None:
            v = self.start_random_km
            need(
                isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v) and v >= 0,
                "start_random_km",
                "must be a radius >= 0 (km) or null",
            )
            need(
                self.start_km is None,
                "start_km",
                "must be null when scenario.start_random_km is set (the start is drawn around the target)",
            )
        need(
            isinstance(self.start_seed, (int, np.integer)) and not isinstance(self.start_seed, bool),
            "start_seed",
            "must be an integer",
        )
        steps = self.duration_h * 60.0 / self.dt_min
        need(
            abs(steps - round(steps)) < 1e-6 and round(steps) >= 1,
            "duration_h",
            f"must be a whole multiple of dt_min={self.dt_min} min",
        )
        if self.alt_min_km is not None and self.alt_max_km is not None:
            need(self.alt_max_km > self.alt_min_km, "alt_max_km", f"must be > alt_min_km={self.alt_min_km}")
        if self.sensors_km is not None:
            arr = np.asarray(self.sensors_km, dtype=float)
            need(arr.ndim == 2 and arr.shape[1] == 3, "sensors_km", "must be a list of [x_km, y_km, alt_km]")
        if self.actuator is None:
            self.actuator = Symmetric(self.u_max_mps)
        for attr in ("bounds", "apply", "commands", "check_band", "u_max"):
            need(
                hasattr(self.actuator, attr),
                "actuator",
                f"must be an actuator (romexp.sim.actuator: Symmetric, RateTable), it has no '{attr}'",
            )
        if isinstance(self.actuator, Symmetric) and abs(self.actuator.u_max_mps - self.u_max_mps) > 1e-12:
            raise ScenarioError(
                f"scenario.actuator.u_max_mps={self.actuator.u_max_mps:g} differs from "
                f"scenario.u_max_mps={self.u_max_mps:g}: set the same value (or only u_max_mps)"
            )
        if self.alt_min_km is not None and self.alt_max_km is not None:
            self.actuator.check_band(self.alt_min_km * KM, self.alt_max_km * KM)

    @property
    def u_max(self) -> float:
        """The largest vertical speed (m/s) of the actuator: the planners' normaliser of u."""
        return float(self.actuator.u_max)

    @property
    def dt(self) -> float:
        return self.dt_min * MINUTE

    @property
    def n_steps(self) -> int:
        return int(round(self.duration_h * 60.0 / self.dt_min))

    def altitude_bounds(self, grid: Grid) -> tuple[float, float]:
        """(z_min, z_max) in m, checked against the data's altitude range."""
        lo = grid.z[0] if self.alt_min_km is None else self.alt_min_km * KM
        hi = grid.z[-1] if self.alt_max_km is None else self.alt_max_km * KM
        for key, v in (("alt_min_km", lo), ("alt_max_km", hi)):
            if not grid.z[0] - 1e-6 <= v <= grid.z[-1] + 1e-6:
                raise ScenarioError(
                    f"scenario.{key}={v / KM:g}: outside the data's altitude range "
                    f"[{grid.z[0] / KM:g}, {grid.z[-1] / KM:g}] km"
                )
        self.actuator.check_band(float(lo), float(hi))
        return float(lo), float(hi)

    def start(self, grid: Grid) -> np.ndarray:
        """Start position (x, y, z) in m; ``start_km=None`` means (-0.3 hx, +0.2 hy) from the domain
        centre, hx and hy the grid's horizontal half-widths ((-150, 100) km on a +-500 km box);
        with ``start_random_km`` a seeded uniform draw in that disc around the target."""
        if self.start_random_km is not None:
            dx, dy = self.random_offset_km()
            return np.array([(self.target_km[0] + dx) * KM, (self.target_km[1] + dy) * KM, self.start_alt_km * KM])
        if self.start_km is None:
            cx, cy = (grid.x[0] + grid.x[-1]) / 2, (grid.y[0] + grid.y[-1]) / 2
            hx, hy = (grid.x[-1] - grid.x[0]) / 2, (grid.y[-1] - grid.y[0]) / 2
            return np.array([cx - 0.3 * hx, cy + 0.2 * hy, self.start_alt_km * KM])
        return np.array([self.start_km[0] * KM, self.start_km[1] * KM, self.start_alt_km * KM])

    def random_offset_km(self) -> tuple[float, float]:
        """(dx, dy) km of the seeded start offset: uniform in the disc of radius start_random_km."""
        u1, u2 = np.random.default_rng([int(self.start_seed), 0x5747A7]).random(2)
        assert self.start_random_km is not None  # called only when a random start is configured
        r = float(self.start_random_km) * np.sqrt(u1)
        return r * np.cos(2 * np.pi * u2), r * np.sin(2 * np.pi * u2)

    def target(self) -> np.ndarray:
        return np.array([self.target_km[0] * KM, self.target_km[1] * KM])

    def sensor_positions(self, grid: Grid) -> np.ndarray:
        """Fixed sensor positions (n, 3) in m."""
        z_lo, z_hi = self.altitude_bounds(grid)
        if self.sensors_km is not None:
            pos = np.asarray(self.sensors_km, dtype=float).reshape(-1, 3) * KM
        else:
            n = self.n_sensors
            cx, cy = (grid.x[0] + grid.x[-1]) / 2, (grid.y[0] + grid.y[-1]) / 2
            rx, ry = (grid.x[-1] - grid.x[0]) / 4, (grid.y[-1] - grid.y[0]) / 4
            ang = 2 * np.pi * np.arange(max(n - 1, 0)) / max(n - 1, 1)
            xy = np.vstack([[cx, cy], np.column_stack([cx + rx * np.cos(ang), cy + ry * np.sin(ang)])])[:n]
            z = np.linspace(z_lo, z_hi, n + 2)[1:-1] if n else np.zeros(0)
            pos = np.column_stack([xy, z]) if n else np.zeros((0, 3))
        self._check_inside(grid, pos, "sensors_km")
        return pos

    def check_domain(self, grid: Grid) -> None:
        """Start, target, sensors and bounds lie in the data domain (raises ScenarioError)."""
        z_lo, z_hi = self.altitude_bounds(grid)
        s = self.start(grid)
        self._check_inside(grid, s[None], "start_km")
        if not z_lo <= s[2] <= z_hi:
            raise ScenarioError(
                f"scenario.start_alt_km={self.start_alt_km}: outside the altitude bounds "
                f"[{z_lo / KM:g}, {z_hi / KM:g}] km"
            )
        t = self.target()
        self._check_inside(grid, np.array([[t[0], t[1], z_lo]]), "target_km")
        half = min(grid.x[-1] - grid.x[0], grid.y[-1] - grid.y[0]) / 2
        if self.radius_km * KM >= half:
            raise ScenarioError(
                f"scenario.radius_km={self.radius_km}: not smaller than the data domain's "
                f"horizontal half-extent {half / KM:.0f} km"
            )
        self.sensor_positions(grid)

    @staticmethod
    def _check_inside(grid: Grid, pos: np.ndarray, key: str) -> None:
        if pos.size and not np.all(grid.contains(pos)):
            bad = pos[~grid.contains(pos)][0] / KM
            raise ScenarioError(
                f"scenario.{key}: position {np.round(bad, 1).tolist()} km is outside the data domain "
                f"x [{grid.x[0] / KM:g}, {grid.x[-1] / KM:g}], y [{grid.y[0] / KM:g}, {grid.y[-1] / KM:g}], "
                f"alt [{grid.z[0] / KM:g}, {grid.z[-1] / KM:g}] km"
            )
