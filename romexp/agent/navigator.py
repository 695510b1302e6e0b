"""romexp's navigator behind a small API, for a simulator that is not romexp's closed loop.

What the caller passes (converted once, at the boundary, to romexp's SI frame):
    t                 s, on the forecast's time axis (contract layout: its ``time`` coordinate;
                      ERA5 layout: seconds since its first valid time);
    position          (x, y, alt): x east and y north of the STATION in ``position_units``
                      ("m", default, or "km"); alt the altitude in m (``altitude="m"``, default)
                      or the pressure in hPa (``altitude="hPa"``: ICAO standard atmosphere,
                      ``romexp.data.era5_geometry.standard_atmosphere_altitude``);
    station           (x, y) of the station in the data's frame (same ``position_units``;
                      (0, 0) = the domain centre for built-in and ERA5 data);
    km_per_degree     None (default): x, y in the data's own frame (ERA5 data: romexp's projection,
                      R = 6371 km); a number: x, y (station and positions) in a frame of that many km
                      per degree about the same centre, e.g. the strato set's and BLE's own km
                      (``romexp.conventions.STRATO_KM_PER_DEGREE`` = 111.32), scaled to the data's
                      frame once (``romexp.conventions``: horizontal frames);
    alt_limits        the altitude band's two ends, in the ``altitude`` unit (any order);
    measured_wind     (u, v) m/s, east and north, measured at the position (noise included), or
                      None when nothing was measured (the first step); measurements taken between
                      two ``act`` calls are passed to ``observe(t, position, wind)`` at their own
                      place and time, and all of them are assimilated at the next ``act``.
Returned: ``Command(u_mps, index, plan, success, solve_time_s)``: the vertical speed to apply
for the next dt (m/s, up positive, already within the actuator's limits), the index of that
command in ``actuator.commands(z)`` = (down, stay, up) for a discrete actuator (else None), and
the plan over the horizon. ``actuator_limits(alt, units)`` gives the actuator's down and up rates
at an altitude in the caller's units (m/s, Pa/s, hPa/min); ``duty(u_mps, alt)`` maps a command
to a three-action simulator's (action, fraction of the step in it, the rest in stay).

One ``act`` is the closed loop's step (``romexp.sim.loop``), the same functions: with the
model's basis at the position (mean ubar, modes C; for an anchored model the error mean ebar
and error modes), y = measured - forecast(x, t) - ebar(x) (anchored) or measured - ubar(x);
``decide``: estimator.step, planner coefficients [forecast coefficients, error forecast] over
the horizon on the planning basis built once by ``reset``, planner.plan, fallback to the
previous plan shifted (else u = 0) on failure, actuator.apply. So the navigator's commands are
run_closed_loop's with the agent as the only sensor (tests/test_agent.py checks it step by step).
No Hydra or MLflow on this path; ``Navigator.from_config`` (``romexp.agent.config``) imports
Hydra inside itself only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import xarray as xr

from romexp.agent.checks import check_fit_on, check_steps
from romexp.agent.forecast import prepare_forecast
from romexp.conventions import KM, MINUTE
from romexp.data.era5_geometry import (
    R_EARTH,
    standard_atmosphere_altitude,
    standard_atmosphere_dpdz,
    standard_atmosphere_pressure,
)
from romexp.errors import ActuatorError, NavigatorError
from romexp.estimators.noise import initial_covariance
from romexp.interfaces import PlanResult
from romexp.sim.actuator import Symmetric
from romexp.sim.step import (
    basis_at_point,
    basis_table,
    decide,
    field_at_point,
    grid_axes,
    make_context,
    observation,
)
from romexp.sim.truth import TrueWind

POSITION_UNITS = {"m": 1.0, "km": KM}
ALTITUDE_UNITS = ("m", "hPa")
RATE_UNITS = {"m/s": None, "Pa/s": 1.0, "hPa/min": MINUTE / 100.0}  # pressure rates: dp/dt per Pa/s
DOWN, STAY, UP = 0, 1, 2  # a three-action simulator's actions, as Command.index


@dataclass(frozen=True)
class Command:
    """The navigator's decision at one call of ``act``."""

    u_mps: float  # vertical speed to apply for the next dt (m/s, up positive)
    index: int | None  # discrete actuator: index in actuator.commands(z) = (down, stay, up)
    plan: np.ndarray  # (N,) planned vertical speeds over the horizon (m/s, as requested)
    success: bool  # the planner succeeded (else the fallback plan was used)
    solve_time_s: float


@dataclass(frozen=True)
class ActuatorLimits:
    """The actuator's rates at one altitude, in ``units``: ``down`` the sink command's, ``up`` the
    climb command's, each the rate of the caller's vertical coordinate (m/s: down <= 0 <= up;
    Pa/s or hPa/min: the pressure's rate, down >= 0 >= up, ICAO standard atmosphere)."""

    down: float
    up: float
    units: str


@dataclass(frozen=True)
class Duty:
    """A command for a three-action simulator: spend ``fraction`` of the step in ``action`` (0 down,
    1 stay, 2 up, as ``Command.index``) and the rest in stay (stay: fraction 1, the whole step)."""

    action: int
    fraction: float


def _finite(name: str, v, unit: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) or not np.isfinite(v):
        raise NavigatorError(f"{name}={v!r}: must be a finite number ({unit})")
    return float(v)


def _number(name: str, v, positive: bool = True) -> float:
    if (
        isinstance(v, bool)
        or not isinstance(v, (int, float, np.floating, np.integer))
        or not np.isfinite(v)
        or (positive and not v > 0)
        or (not positive and v < 0)
    ):
        raise NavigatorError(f"{name}={v!r}: must be a {'positive' if positive else 'non-negative'} number")
    return float(v)


def _vector(name: str, v, sizes: tuple[int, ...], unit: str) -> np.ndarray:
    try:
        a = np.asarray(v, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        a = np.zeros(0)
    if a.size not in sizes or not np.all(np.isfinite(a)):
        raise NavigatorError(f"{name}={v!r}: must be {' or '.join(map(str, sizes))} finite numbers ({unit})")
    return a


class Navigator:
    """Estimator + planner on a fitted flow model, driven one sampling instant at a time.

    flow_model, estimator, planner: romexp components (``romexp.interfaces``); the model may be
        fitted already, else call ``fit(train)``.
    actuator: ``romexp.sim.actuator`` (Symmetric(u_max_mps) when None); ``reset`` may replace it.
    dt_s: the sampling step (s): ``act`` is meant to be called every dt_s; the planner's
        horizon must be a whole number of steps.
    radius_km: the station's radius (planners' TWR cost); noise_mps: the wind sensor's noise std.
    position_units, altitude, km_per_degree: what the caller passes (module docstring).
    fit_on: what ``fit()`` without data fits on (``from_config``'s data group): "train" its training
        episodes, "all" every episode of the set (``StratoSource.load_all``; nothing held out).
    """

    def __init__(
        self,
        flow_model,
        estimator,
        planner,
        actuator=None,
        dt_s: float = 600.0,
        radius_km: float = 50.0,
        noise_mps: float = 0.5,
        u_max_mps: float = 1.0,
        position_units: str = "m",
        altitude: str = "m",
        km_per_degree: float | None = None,
        fit_on: str = "train",
    ):
        for name, obj, meth in (
            ("flow_model", flow_model, "forecast"),
            ("estimator", estimator, "step"),
            ("planner", planner, "plan"),
        ):
            if not callable(getattr(obj, meth, None)):
                raise NavigatorError(f"{name}={obj!r}: has no {meth}(); pass a romexp {name.replace('_', ' ')}")
        if getattr(estimator, "uses_truth", False):
            raise NavigatorError(
                f"estimator={type(estimator).__name__}: it reads the true wind (an oracle); a "
                "navigator has measurements only: choose ekf, ukf, gp or open_loop"
            )
        if position_units not in POSITION_UNITS:
            raise NavigatorError(f"position_units={position_units!r}: must be one of {sorted(POSITION_UNITS)}")
        if altitude not in ALTITUDE_UNITS:
            raise NavigatorError(f"altitude={altitude!r}: must be one of {list(ALTITUDE_UNITS)} (m or pressure in hPa)")
        self.fit_on = check_fit_on(fit_on)
        self.km_per_degree = None
        self._frame = 1.0  # the caller's horizontal unit of position_units -> the data's frame
        if km_per_degree is not None:
            self.km_per_degree = _number("km_per_degree", km_per_degree)
            self._frame = R_EARTH * np.pi / 180.0 / (self.km_per_degree * KM)
        self.flow_model, self.estimator, self.planner = flow_model, estimator, planner
        self.actuator = actuator
        self.dt_s = _number("dt_s", dt_s)
        self.radius_km = _number("radius_km", radius_km)
        self.noise_mps = _number("noise_mps", noise_mps, positive=False)
        self.u_max_mps = _number("u_max_mps", u_max_mps)
        self.position_units, self.altitude = position_units, altitude
        self.n_steps = check_steps(planner, self.dt_s)
        self.source = None  # a data source (from_config): fit() without data loads its train span
        self.origin_: tuple[float, float] | None = None  # (lat0, lon0) of the training data, when they are ERA5's

    # ------------------------------------------------------------------ building
    @classmethod
    def from_config(cls, overrides=(), config_dir=None, **kwargs) -> Navigator:
        """Compose romexp's Hydra configs (``romexp.agent.config``; Hydra is imported there only)."""
        from romexp.agent.config import navigator_from_config

        return navigator_from_config(cls, overrides, config_dir, **kwargs)

    def fit(self, train: xr.Dataset | None = None) -> Navigator:
        """Fit the flow model on ``train`` (contract layout), or on the config's data source: its
        train span (``fit_on="train"``) or every episode (``fit_on="all"``). ``train_`` keeps what it saw."""
        if train is None:
            if self.source is None:
                raise NavigatorError(
                    "fit(train=None): no training data; pass train (a contract Dataset) "
                    "or build the navigator with from_config (it knows the data group)"
                )
            if self.fit_on == "all":
                if not callable(getattr(self.source, "load_all", None)):
                    raise NavigatorError(
                        f"fit_on='all': the data group ({type(self.source).__name__}) has no episodes to fit "
                        "on all of; use data=strato, fit_on='train', or pass train to fit()"
                    )
                train = self.source.load_all()
            else:
                train = self.source.load().train
        self.flow_model.fit(train)
        self.train_ = train
        if "lat0" in train.attrs and "lon0" in train.attrs:
            self.origin_ = (float(train.attrs["lat0"]), float(train.attrs["lon0"]))
        return self

    def _to_m(self, xy) -> np.ndarray:
        return np.asarray(xy, float) * (POSITION_UNITS[self.position_units] * self._frame)

    def _alt_m(self, z) -> np.ndarray:
        z = np.atleast_1d(np.asarray(z, float))
        return z if self.altitude == "m" else standard_atmosphere_altitude(z * 100.0)

    # ------------------------------------------------------------------ episode
    def reset(
        self,
        forecast: xr.Dataset | None = None,
        station=(0.0, 0.0),
        alt_limits=None,
        actuator=None,
        t0: float = 0.0,
        t_end: float | None = None,
    ) -> Navigator:
        """Start an episode at time ``t0`` (s) that lasts to ``t_end`` (default t0 + one horizon).

        ``forecast``: the coming episode's forecast (``romexp.agent.forecast``: contract or ERA5
        layout; put on the model's grid); required by an anchored model, ignored otherwise.
        Builds the planning basis, resets the estimator and sets the planner up, once."""
        model = self.flow_model
        basis = getattr(model, "basis_", None)
        if basis is None:
            raise NavigatorError("reset: the flow model is not fitted; call fit(train) first or pass a fitted model")
        grid = basis.grid
        if isinstance(t0, bool) or not isinstance(t0, (int, float, np.floating, np.integer)) or not np.isfinite(t0):
            raise NavigatorError(f"t0={t0!r}: must be a finite time in s")
        t0 = float(t0)
        t_end = t0 + self.n_steps * self.dt_s if t_end is None else float(t_end)
        if not np.isfinite(t_end) or t_end < t0:
            raise NavigatorError(f"t_end={t_end!r}: must be a time (s) >= t0={t0:g}")
        st = self._to_m(_vector("station", station, (2,), self.position_units))
        z = (
            np.array([grid.z[0], grid.z[-1]])
            if alt_limits is None
            else self._alt_m(_vector("alt_limits", alt_limits, (2,), self.altitude))
        )
        z_lo, z_hi = float(min(z)), float(max(z))
        if not (grid.z[0] - 1e-6 <= z_lo < z_hi <= grid.z[-1] + 1e-6):
            raise NavigatorError(
                f"alt_limits={alt_limits!r} ({self.altitude}): the band [{z_lo:.0f}, {z_hi:.0f}] m "
                f"must be a non-empty part of the model's altitudes [{grid.z[0]:.0f}, {grid.z[-1]:.0f}] m"
            )
        if not np.all(grid.contains(np.array([[st[0], st[1], z_lo]]))):
            raise NavigatorError(
                f"station={tuple(station)!r} ({self.position_units}): outside the model's domain "
                f"x [{grid.x[0]:.0f}, {grid.x[-1]:.0f}] m, y [{grid.y[0]:.0f}, {grid.y[-1]:.0f}] m"
            )
        act = actuator if actuator is not None else self.actuator
        act = Symmetric(self.u_max_mps) if act is None else act
        try:
            act.check_band(z_lo, z_hi)  # a rate table must cover the band
        except ActuatorError:
            lo, hi = getattr(act, "altitude_range", (grid.z[0], grid.z[-1]))
            if self.altitude == "hPa":
                p_top, p_bottom = standard_atmosphere_pressure([hi, lo]) / 100.0
                have = f"[{p_top:.1f}, {p_bottom:.1f}] hPa"
            else:
                have = f"[{lo:.0f}, {hi:.0f}] m"
            raise NavigatorError(
                f"alt_limits={alt_limits!r} ({self.altitude}): the actuator's rate table covers {have} only; "
                "give alt_limits inside it (or an actuator whose table covers the band)"
            ) from None
        comps = tuple(basis.components)
        self.pbasis_, self._fc = None, None
        if getattr(model, "anchored", False):
            if forecast is None:
                raise NavigatorError(
                    "reset: forecast=None, but the flow model is anchored on a forecast: pass the "
                    "episode's forecast (contract or ERA5 layout)"
                )
            ds = prepare_forecast(forecast, grid, comps, t0, t_end, self.origin_)
            self.forecast_ = ds
            fc = TrueWind(ds, comps, forecast=True)
            self._fc = (fc.bracket, fc.fields.reshape(fc.fields.shape[0], len(comps), -1))
            self.pbasis_ = model.planning_basis(ds)
        self.band_, self.station_ = (z_lo, z_hi), st
        self.actuator_ = act
        self._axes, self._table = grid_axes(grid), basis_table(basis)
        self._slot = [("u", "v", "w").index(c) for c in comps]
        self._iuv = [comps.index("u"), comps.index("v")]
        self._z = (z_lo, z_hi)
        pb = basis if self.pbasis_ is None else self.pbasis_.basis
        self.planner.setup(
            make_context(pb, self.dt_s, self.n_steps, st, self.band_, act.u_max, self.radius_km * KM, act, t0=t0)
        )
        r = basis.n_modes
        if r:
            self.estimator.reset(model, np.zeros(r), initial_covariance(basis), self.dt_s)
        self._prev: PlanResult | None = None
        self._pending: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
        self.t0_ = t0
        return self

    # ------------------------------------------------------------------ one sampling instant
    def position_m(self, position) -> np.ndarray:
        """(3,) position in the data's frame (m) of a caller's ``position`` (module docstring)."""
        p = _vector("position", position, (3,), f"x, y in {self.position_units}, altitude in {self.altitude}")
        out = np.empty(3)
        out[:2] = self.station_ + self._to_m(p[:2])
        out[2] = p[2] if self.altitude == "m" else self._alt_m(p[2])[0]
        return out

    def _actuator(self):
        act = getattr(self, "actuator_", None) or self.actuator
        return Symmetric(self.u_max_mps) if act is None else act

    def actuator_limits(self, alt, units: str = "m/s") -> ActuatorLimits:
        """The actuator's down (sink) and up (climb) rates at ``alt`` (the navigator's ``altitude``
        unit: m, or a pressure in hPa), in ``units``: "m/s" (the vertical speed, up positive),
        "Pa/s" or "hPa/min" (the pressure's rate: the speed times dp/dz of the ICAO standard
        atmosphere at the altitude, so down > 0 > up). The actuator is reset's (else the one given
        to the navigator, else Symmetric(u_max_mps)); a rate table is read at the altitude."""
        if units not in RATE_UNITS:
            raise NavigatorError(f"units={units!r}: must be one of {list(RATE_UNITS)}")
        z = self._alt_m(_finite("alt", alt, "the altitude in m" if self.altitude == "m" else "a pressure in hPa"))
        lo, hi = (float(np.asarray(b, float).reshape(-1)[0]) for b in self._actuator().bounds(z))
        factor = RATE_UNITS[units]
        if factor is None:
            return ActuatorLimits(down=lo, up=hi, units=units)
        dpdz = float(standard_atmosphere_dpdz(z)[0]) * factor  # Pa/m -> units per (m/s)
        return ActuatorLimits(down=lo * dpdz, up=hi * dpdz, units=units)

    def duty(self, u_mps, alt) -> Duty:
        """A vertical speed ``u_mps`` (m/s, e.g. ``Command.u_mps``) at ``alt`` (the ``altitude`` unit)
        as a three-action simulator's command: (UP, u / climb) for u > 0, (DOWN, u / -sink) for u < 0,
        (STAY, 1.0) for u = 0: spend the fraction of the step in the action, the rest in stay, so
        that the mean speed over the step is u. A speed past the limit (or a limit of 0) saturates
        (fraction 1, or stay). Rates at ``alt`` by ``actuator_limits``; the same fraction holds for
        the pressure's rate, the two being proportional at one altitude."""
        u = _finite("u_mps", u_mps, "m/s, up positive")
        lim = self.actuator_limits(alt, "m/s")
        if u > 0 and lim.up > 0:
            return Duty(UP, float(min(1.0, u / lim.up)))
        if u < 0 and lim.down < 0:
            return Duty(DOWN, float(min(1.0, u / lim.down)))
        return Duty(STAY, 1.0)

    def observe(self, t: float, position, wind) -> None:
        """Keep one measurement (u, v) m/s taken at ``position`` and time ``t`` (s) for the next ``act``,
        which assimilates every kept one (each with the basis and the forecast at its own place and time)."""
        if not hasattr(self, "band_"):
            raise NavigatorError("observe: call reset(forecast, ...) first")
        if isinstance(t, bool) or not isinstance(t, (int, float, np.floating, np.integer)) or not np.isfinite(t):
            raise NavigatorError(f"t={t!r}: must be a finite time in s")
        x = self.position_m(position)
        meas = _vector("wind", wind, (2, 3), "u, v in m/s; None when nothing was measured")[:2]
        b = basis_at_point(self._axes, self._table, x)
        y = meas
        if self._fc is not None:
            y = meas - field_at_point(self._axes, self._fc[0], self._fc[1], x, float(t), self._slot)[:2]
        iu, iv = self._iuv
        self._pending.append((x, y, b[[iu, iv], 0], b[[iu, iv], 1:]))

    def act(self, t: float, position, measured_wind=None) -> Command:
        """The command for the next dt from the measurement at ``position`` and time ``t`` (module docstring)."""
        if not hasattr(self, "band_"):
            raise NavigatorError("act: call reset(forecast, ...) first")
        if isinstance(t, bool) or not isinstance(t, (int, float, np.floating, np.integer)) or not np.isfinite(t):
            raise NavigatorError(f"t={t!r}: must be a finite time in s")
        x = self.position_m(position)
        if measured_wind is not None:
            meas = _vector("measured_wind", measured_wind, (2, 3), "u, v in m/s; None when nothing was measured")
            self.observe(t, position, meas)
        pend, self._pending = self._pending, []
        r = self.flow_model.basis_.n_modes
        if pend:
            obs = observation(
                float(t),
                np.array([p[0] for p in pend]),
                np.concatenate([p[1] for p in pend]),
                np.concatenate([p[2] for p in pend]),
                np.concatenate([p[3] for p in pend]),
                self.noise_mps,
            )
        else:  # nothing measured since the last act: the estimator predicts only
            obs = observation(float(t), np.zeros((0, 3)), np.zeros(0), np.zeros(0), np.zeros((0, r)), self.noise_mps)
        dec = decide(
            self.flow_model,
            self.estimator,
            self.planner,
            self.actuator_,
            self.pbasis_,
            obs,
            x,
            float(t),
            self.dt_s,
            self.n_steps,
            self._prev,
        )
        self._prev = dec.plan
        index = None
        if getattr(self.actuator_, "discrete", False):
            index = int(np.argmin(np.abs(np.asarray(self.actuator_.commands(x[2]), float).reshape(-1) - dec.u)))
        self.a_hat_ = dec.a_hat
        return Command(u_mps=dec.u, index=index, plan=dec.plan.u.copy(), success=dec.ok, solve_time_s=dec.solve_time)
