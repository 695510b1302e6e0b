"""romexp's altitude navigator (``romexp.agent.Navigator``) flown as a three-action balloon.

``Navigator`` plans a continuous vertical speed on an altitude-gridded flow model (the SQP or RTI
MPC, the DP planners); a superpressure balloon such as BLE's has three actions (pump = down, stay,
vent = up) every step. ``DutyCycleNavigator`` gives the navigator the interface of
``romexp.agent.PressureNavigator`` (``reset(forecast, lat_deg, lon_deg, start, duration_s,
p_floor_pa)``, ``observe``, ``act -> .action``), so that ``romexp-ble`` flies it in BLE's simulator
and in romexp's own:

- ``reset``: the episode's forecast (``romexp.agent.pressure.forecast_from_grid`` layout: u, v on
  time s, pressure Pa, y, x m from the station) becomes a contract Dataset on altitude (the ICAO
  standard atmosphere of each pressure, ``romexp.data.era5_geometry``), the flow model is fitted
  on it when ``fit_on_forecast`` (a model without error modes, ``flow_model=forecast``: the grid
  only; the truth is set to the forecast, so nothing is learnt from any truth), and the
  navigator is reset with the station at (0, 0) and the band from the floor's pressure to the top
  of the actuator's rate table (clipped to the table: the navigator's band must lie inside it);
- every ``steps_per_command`` acts (the navigator's ``dt_s`` is that many simulator steps): the
  measurements kept by ``observe`` are assimilated and the navigator's vertical speed ``u`` becomes
  ``Navigator.duty(u, p)``: (action, fraction); the first round(fraction x steps_per_command) steps
  of the command are spent in the action, the rest in stay, so that the mean speed over the
  command is the planned one at the actuator's rates.

Positions are (x, y, p): m east and north of the station, Pa (``romexp.conventions``).
"""

from __future__ import annotations

import datetime as dt
import time
from dataclasses import dataclass

import numpy as np
import xarray as xr

from romexp.agent.navigator import STAY, Navigator
from romexp.data.era5_geometry import standard_atmosphere_altitude, standard_atmosphere_pressure
from romexp.errors import NavigatorError


@dataclass(frozen=True)
class DutyCommand:
    """The action for one simulator step: 0 down, 1 stay, 2 up; ``new`` when a command was planned."""

    action: int
    new: bool
    u_mps: float  # the command's planned vertical speed (m/s, up positive)
    fraction: float  # of the command's steps spent in ``action``'s direction
    solve_time_s: float


def contract_forecast(forecast: xr.Dataset) -> xr.Dataset:
    """A ``forecast_from_grid`` Dataset (u, v on time, pressure, y, x) as a contract Dataset on
    altitude z (ICAO standard atmosphere; ascending) with truth = forecast (``u``, ``v``,
    ``forecast_u``, ``forecast_v`` on time, z, y, x)."""
    p = np.asarray(forecast["pressure"].values, float)
    order = np.argsort(-p)  # highest pressure = lowest altitude first
    z = standard_atmosphere_altitude(p[order])
    u = np.asarray(forecast["u"].values, float)[:, order]
    v = np.asarray(forecast["v"].values, float)[:, order]
    dims = ("time", "z", "y", "x")
    coords = {
        "time": np.asarray(forecast["time"].values, float),
        "z": z,
        "y": np.asarray(forecast["y"].values, float),
        "x": np.asarray(forecast["x"].values, float),
    }
    pairs = (("u", u), ("v", v), ("forecast_u", u), ("forecast_v", v))
    data = {name: (dims, a, {"units": "m s-1"}) for name, a in pairs}
    return xr.Dataset(data, coords=coords, attrs={"t0": 0.0, "forecast_issue_time": 0.0})


class DutyCycleNavigator:
    """A ``Navigator`` behind ``PressureNavigator``'s interface, commands as duty cycles (module docstring).

    navigator: a ``romexp.agent.Navigator`` with ``position_units="m"`` and ``altitude="hPa"``
        (nested ``_target_``; its ``dt_s`` = ``steps_per_command`` x ``step_s``).
    step_s: the simulator's step (s; BLE's 180).
    fit_on_forecast: fit the flow model at every reset on the episode's forecast (only for a model
        without error modes; else pass a fitted one and False).
    """

    def __init__(self, navigator: Navigator, step_s: float = 180.0, fit_on_forecast: bool = True):
        if not isinstance(navigator, Navigator):
            raise NavigatorError(f"navigator={navigator!r}: must be a romexp.agent.Navigator")
        if navigator.position_units != "m" or navigator.altitude != "hPa":
            raise NavigatorError(
                f"navigator: position_units={navigator.position_units!r}, altitude={navigator.altitude!r}; "
                "a duty-cycle navigator passes m and hPa (set position_units: m, altitude: hPa)"
            )
        if isinstance(step_s, bool) or not isinstance(step_s, (int, float)) or not step_s > 0:
            raise NavigatorError(f"step_s={step_s!r}: must be a positive number (s, the simulator's step)")
        n = navigator.dt_s / float(step_s)
        if abs(n - round(n)) > 1e-9 or round(n) < 1:
            raise NavigatorError(
                f"navigator.dt_s={navigator.dt_s:g}: must be a whole number (>= 1) of step_s={step_s:g} s"
            )
        self.nav = navigator
        self.step_s = float(step_s)
        self.steps_per_command = int(round(n))
        self.fit_on_forecast = bool(fit_on_forecast)
        self.correction = None  # no forecast correction of its own (the estimator is the navigator's)

    def reset(
        self,
        forecast: xr.Dataset,
        lat_deg: float,
        lon_deg: float,
        start: dt.datetime,
        duration_s: float,
        p_floor_pa: float,
    ) -> DutyCycleNavigator:
        """Start an episode (``PressureNavigator.reset``'s arguments; the sun's are not used)."""
        tic = time.perf_counter()
        ds = contract_forecast(forecast)
        if self.fit_on_forecast:
            self.nav.fit(ds)
        act = self.nav.actuator
        lo, hi = getattr(act, "altitude_range", (float(ds.z[0]), float(ds.z[-1])))
        z_floor = float(standard_atmosphere_altitude(np.array([float(p_floor_pa)]))[0])
        z_lo, z_hi = max(z_floor, lo, float(ds.z[0])), min(hi, float(ds.z[-1]))
        if not z_lo < z_hi:
            raise NavigatorError(
                f"p_floor_pa={p_floor_pa!r}: no altitude band between it and the top of the actuator's table "
                f"and the forecast ({z_hi:.0f} m)"
            )
        p_band = standard_atmosphere_pressure(np.array([z_lo, z_hi])) / 100.0  # hPa
        self.nav.reset(ds, station=(0.0, 0.0), alt_limits=tuple(p_band), t0=0.0, t_end=float(duration_s))
        self.ceiling = float(p_band[1]) * 100.0  # Pa: the band's top
        self._queue: list[int] = []
        self._last: tuple[float, float] = (0.0, 0.0)
        self.n_replans_ = 0
        self.n_failed_ = 0  # commands whose plan failed (the navigator's fallback flew)
        self.reset_time_s_ = time.perf_counter() - tic
        return self

    def observe(self, t: float, position, wind) -> None:
        """Keep a measurement (u, v) m/s taken at (x, y, p) and t (s) for the next command."""
        x, y, p = (float(c) for c in position)
        self.nav.observe(t, (x, y, p / 100.0), wind)

    def act(self, t: float, position, measured_wind=None) -> DutyCommand:
        """The action for the next simulator step from the state (x m, y m, p Pa) at t (s)."""
        tic = time.perf_counter()
        x, y, p = (float(c) for c in position)
        if measured_wind is not None:
            self.observe(t, position, measured_wind)
        if self._queue:
            return DutyCommand(self._queue.pop(0), False, *self._last, time.perf_counter() - tic)
        cmd = self.nav.act(float(t), (x, y, p / 100.0))
        duty = self.nav.duty(cmd.u_mps, p / 100.0)
        k = self.steps_per_command
        n_on = k if duty.action == STAY else int(round(duty.fraction * k))
        self._queue = [duty.action] * n_on + [STAY] * (k - n_on)
        self._last = (float(cmd.u_mps), float(duty.fraction))
        self.n_replans_ += 1
        self.n_failed_ += int(not cmd.success)
        return DutyCommand(self._queue.pop(0), True, *self._last, time.perf_counter() - tic)


__all__ = ["DutyCommand", "DutyCycleNavigator", "contract_forecast"]
