"""A navigator for a balloon that steers by pressure with three actions (down, stay, up).

This is the navigator of real superpressure balloons and of the Balloon Learning Environment
(BLE): the state is (x, y) east/north of the station (m) and the pressure p (Pa); the commands
are pump (down: p rises), stay, vent (up: p falls), at rates that depend on the pressure and on
the sun (``romexp.sim.sun.PressureRates``: pumping runs on the battery). What it uses, as a
real balloon has it: the episode's forecast, the time of day (``start`` + t), the station's
latitude/longitude (for the sun), and the wind the balloon measures where it is.

Algorithm (``romexp.planners.pressure_dp``):
1. ``reset``: one backward DP over the whole episode on the forecast, on a node grid of
   ``grid_km`` over +-``half_width_km`` x ``n_levels`` pressures from ``p_top_pa`` to the floor
   given, at stages of ``stage_min``: the value V = hours outside ``radius_km`` until the end.
2. every ``replan_min`` (and when the balloon nears the window's edge): a DP over the next
   ``horizon_h``, on the nodes within +-``window_km`` of the balloon, on the forecast corrected
   by the GP of the measured forecast error (``correction``: ``romexp.estimators.error_gp.ErrorGP``; None =
   the raw forecast), with step 1's value at its end as the terminal cost. With ``spread`` = n > 1
   a scheduled replan's stages are computed over the n acts up to it, the latest (farthest) stages
   first, each with the correction of its act, so that no act pays for a whole DP (the correction
   is evaluated every ``coarse`` nodes and ``coarse_time_min``, multilinear between); the stages
   nearest in time are computed last, at the replan, with the newest measurements;
3. every ``act``: the action of least value one stage ahead from the EXACT state (x, y, p, t)
   (corrected wind at the point, the rates now, the step-2 value interpolated in time and
   space), ties to ``stay``.
The ceiling (the least pressure venting reaches, 5.6-6.2 kPa in BLE) is learned in flight: it
starts at ``ceiling_init_pa`` (default: the rate table's 10 % quantile of the measured
ceilings) and moves to the pressure where a vent command last failed to lower the pressure.

Units (``romexp.conventions``): SI inside; ``position = (x, y, p)`` in m, m, Pa; t in s since
the episode's start; winds (u, v) in m/s east/north.
"""

from __future__ import annotations

import datetime as dt
import time
from dataclasses import dataclass

import numpy as np
import xarray as xr

from romexp.conventions import HOUR, KM, MINUTE
from romexp.planners.pressure_dp import (
    backward_values,
    field_point,
    grid_wind,
    interp_matrix,
    q_values,
    terminal_value,
)
from romexp.sim.sun import PressureRates, solar_elevation_deg, unix_seconds

DOWN, STAY, UP = 0, 1, 2
FORECAST_DIMS = ("time", "pressure", "y", "x")


class PressureNavigatorError(ValueError):
    """A pressure navigator's argument is not usable; the message names it and the fix."""


@dataclass(frozen=True)
class PressureCommand:
    """The navigator's decision at one ``act``."""

    action: int  # 0 down (pump), 1 stay, 2 up (vent)
    q: np.ndarray  # (3,) values of the actions (hours outside the radius to the episode's end)
    replanned: bool  # a new horizon plan was installed at this call
    solve_time_s: float
    n_stages: int = 0  # horizon-DP stages computed at this call (``spread`` spreads them over acts)


@dataclass
class _Plan:
    """A horizon DP in progress: stages [done, M) of times tm on the window are computed (V)."""

    T: float  # its first stage's time (s)
    tm: np.ndarray  # (M + 1,) stage times (s)
    win: tuple[slice, slice]  # (y, x) slices of the global node grid
    yg: np.ndarray
    xg: np.ndarray
    done: int  # the first computed stage (M: none yet)
    V: list  # values of stages done..M, (K, ny, nx) float64 each


def forecast_from_grid(u, v, x_km, y_km, pressure_pa, time_h) -> xr.Dataset:
    """A forecast Dataset (u, v on time s, pressure Pa, y m, x m) from arrays ordered (x, y, p, t)."""
    u, v = (np.transpose(np.asarray(a, float), (3, 2, 1, 0)) for a in (u, v))
    coords = {
        "time": np.asarray(time_h, float) * HOUR,
        "pressure": np.asarray(pressure_pa, float),
        "y": np.asarray(y_km, float) * KM,
        "x": np.asarray(x_km, float) * KM,
    }
    return xr.Dataset({"u": (FORECAST_DIMS, u), "v": (FORECAST_DIMS, v)}, coords=coords)


def _positive(key: str, v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) or not np.isfinite(v) or v <= 0:
        raise PressureNavigatorError(f"navigator.{key}={v!r}: must be a positive number")
    return float(v)


def _point(v, n: int, what: str) -> np.ndarray:
    try:
        a = np.asarray(v, float).reshape(-1)
    except (TypeError, ValueError):
        a = np.zeros(0)
    if a.size != n or not np.all(np.isfinite(a)):
        raise PressureNavigatorError(f"{what}={v!r}: must be {n} finite numbers")
    return a


class PressureNavigator:
    """Forecast DP + in-flight error correction for a three-action balloon (module docstring)."""

    def __init__(
        self,
        rates: PressureRates | None = None,
        correction=None,
        grid_km: float = 10.0,
        half_width_km: float = 400.0,
        window_km: float = 250.0,
        n_levels: int = 25,
        p_top_pa: float = 5500.0,
        stage_min: float = 15.0,
        horizon_h: float = 6.0,
        replan_min: float = 30.0,
        radius_km: float = 50.0,
        shaping: float = 0.02,
        return_speed_mps: float = 5.0,
        ceiling_init_pa: float | None = None,
        coarse: int = 3,
        coarse_time_min: float = 60.0,
        spread: int = 1,
        pump_memory_h: float | None = None,
    ):
        self.rates = rates if rates is not None else PressureRates()
        if correction is not None and not all(callable(getattr(correction, m, None)) for m in ("add", "mean_grid")):
            raise PressureNavigatorError(
                f"navigator.correction={correction!r}: needs add() and mean_grid() "
                "(romexp.estimators.error_gp.ErrorGP), or null for the raw forecast"
            )
        self.correction = correction
        self.h = _positive("grid_km", grid_km) * KM
        self.half_width = _positive("half_width_km", half_width_km) * KM
        self.window = _positive("window_km", window_km) * KM
        if isinstance(n_levels, bool) or not isinstance(n_levels, int) or n_levels < 3:
            raise PressureNavigatorError(f"navigator.n_levels={n_levels!r}: must be an integer >= 3")
        if isinstance(coarse, bool) or not isinstance(coarse, int) or coarse < 1:
            raise PressureNavigatorError(f"navigator.coarse={coarse!r}: must be an integer >= 1")
        if isinstance(spread, bool) or not isinstance(spread, int) or spread < 1:
            raise PressureNavigatorError(f"navigator.spread={spread!r}: must be an integer >= 1")
        self.n_levels, self.coarse, self.spread = n_levels, coarse, spread
        self.p_top = _positive("p_top_pa", p_top_pa)
        self.coarse_time = _positive("coarse_time_min", coarse_time_min) * MINUTE
        self.stage = _positive("stage_min", stage_min) * MINUTE
        self.horizon = _positive("horizon_h", horizon_h) * HOUR
        self.replan = _positive("replan_min", replan_min) * MINUTE
        self.radius = _positive("radius_km", radius_km) * KM
        self.eps = float(shaping)
        self.return_speed = _positive("return_speed_mps", return_speed_mps)
        self.pump_memory = None if pump_memory_h is None else _positive("pump_memory_h", pump_memory_h) * HOUR
        if ceiling_init_pa is None:
            q = getattr(self.rates, "ceiling_quantiles", None)
            ceiling_init_pa = float(q[1]) if q is not None else self.p_top
        self.ceiling_init = _positive("ceiling_init_pa", ceiling_init_pa)
        n = self.horizon / self.stage
        if abs(n - round(n)) > 1e-9:
            raise PressureNavigatorError(
                f"navigator.horizon_h={horizon_h!r}: must be a whole number of stages (stage_min={stage_min!r})"
            )
        self.n_horizon = int(round(n))

    # ------------------------------------------------------------------ episode
    def reset(
        self,
        forecast: xr.Dataset,
        lat_deg: float,
        lon_deg: float,
        start: dt.datetime,
        duration_s: float,
        p_floor_pa: float,
    ) -> PressureNavigator:
        """Start an episode: ``forecast`` (``forecast_from_grid`` layout: u, v on time s since the
        start, pressure Pa, y, x m from the station), the station's latitude/longitude (deg), the
        start's date and time (``datetime``, any time zone; naive = UTC), the episode's length (s)
        and the highest pressure the balloon may go down to (Pa). Runs the episode's DP."""
        tic = time.perf_counter()
        missing = [v for v in ("u", "v") if v not in forecast]
        if missing or any(tuple(forecast[v].dims) != FORECAST_DIMS for v in ("u", "v")):
            raise PressureNavigatorError(
                f"forecast: needs u and v with dims {FORECAST_DIMS} (romexp.agent.pressure.forecast_from_grid)"
            )
        if not isinstance(start, dt.datetime):
            raise PressureNavigatorError(f"start={start!r}: must be a datetime (the episode's start, any time zone)")
        self.duration = _positive("duration_s", duration_s)
        self.p_floor = _positive("p_floor_pa", p_floor_pa)
        if not self.p_floor > self.p_top + 1000.0:
            raise PressureNavigatorError(
                f"p_floor_pa={p_floor_pa!r}: must exceed navigator.p_top_pa={self.p_top:g} by 1 kPa or more"
            )
        ft = forecast["time"].values.astype(float)
        if ft[0] > 1e-6 or ft[-1] < self.duration - 1e-6:
            raise PressureNavigatorError(
                f"forecast: its times [{ft[0] / HOUR:g}, {ft[-1] / HOUR:g}] h do not cover the episode "
                f"[0, {self.duration / HOUR:g}] h; give the episode's whole forecast"
            )
        self.lat, self.lon = float(lat_deg), float(lon_deg)
        self.t_start_unix = float(unix_seconds(start.astimezone(dt.UTC) if start.tzinfo else start))
        self.F = np.ascontiguousarray(np.stack([forecast["u"].values, forecast["v"].values], axis=-1), dtype=float)
        self.ft = ft
        self.fp = forecast["pressure"].values.astype(float)
        self.fy = forecast["y"].values.astype(float)
        self.fx = forecast["x"].values.astype(float)
        n = int(round(self.half_width / self.h))
        self.xg = self.yg = np.arange(-n, n + 1) * self.h
        self.pg = np.linspace(self.p_top, self.p_floor, self.n_levels)
        eye = np.eye(ft.size)
        self.Fg = grid_wind(
            self.F,
            eye,
            interp_matrix(self.fp, self.pg),
            interp_matrix(self.fy, self.yg),
            interp_matrix(self.fx, self.xg),
        )  # (T, K, ny, nx, 2)
        self.ceiling = self.ceiling_init
        self._pump: tuple[float, float] = (0.0, 0.0)  # (log of the last measured pump ratio, its time s)
        self.pump_ratio_ = float("nan")  # the last measured one (BLE: 0.6-2.7 x the table's median)
        S = int(np.ceil(self.duration / self.stage - 1e-9))
        self.ts = np.arange(S + 1) * self.stage
        self.V_T = terminal_value(self.xg, self.yg, self.n_levels, self.radius, self.return_speed)
        self.V_, _ = backward_values(
            lambda s: self._forecast_nodes(float(self.ts[s])),
            lambda s: self._rates(float(self.ts[s]) + 0.5 * self.stage),
            S,
            self.V_T,
            self.pg,
            self.yg,
            self.xg,
            self.stage,
            self.radius,
            self.eps,
            p_ceil=self.ceiling,
        )
        if self.correction is not None:
            self.correction.reset()
        self.local_: np.ndarray | None = None
        self._pending: _Plan | None = None
        self._n_stages = 0
        self.t_plan_ = -np.inf
        self._prev: tuple[float, float, int] | None = None
        self.reset_time_s_ = time.perf_counter() - tic
        self.n_replans_ = 0
        return self

    def _forecast_nodes(self, t: float, win: tuple[slice, slice] = (slice(None), slice(None))) -> np.ndarray:
        """(K, ny, nx, 2) forecast wind at the nodes (of the window ``win`` = (y, x) slices) at time t."""
        w = interp_matrix(self.ft, np.array([t]))[0]
        i = int(np.flatnonzero(w)[0])
        j = min(i + 1, w.size - 1)
        a = self.Fg[i][:, win[0], win[1]]
        return a if w[j] == 0.0 or j == i else w[i] * a + w[j] * self.Fg[j][:, win[0], win[1]]

    def sun_elevation_deg(self, t: float) -> float:
        return float(solar_elevation_deg(self.lat, self.lon, self.t_start_unix + t))

    def pump_factor(self, t: float) -> float:
        """The learned pump rate's factor on the table's at time t (s): 1 without ``pump_memory_h``
        or a measurement; else the last measured ratio, relaxing to 1 (in log) with that time constant."""
        if self.pump_memory is None:
            return 1.0
        log_ratio, t_obs = self._pump
        return float(np.exp(log_ratio * np.exp(-max(0.0, float(t) - t_obs) / self.pump_memory)))

    def _rates(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        up, down = self.rates.rates(self.pg, self.sun_elevation_deg(t))
        return up, down * self.pump_factor(t)

    def _global_value(self, t: float) -> np.ndarray:
        f = np.clip(t / self.stage, 0.0, self.ts.size - 1.0)
        i = min(int(f), self.ts.size - 2)
        w = f - i
        return (1.0 - w) * self.V_[i].astype(float) + w * self.V_[i + 1].astype(float)

    def forecast_point(self, x: float, y: float, p: float, t: float) -> np.ndarray:
        """(2,) forecast wind (m/s) at one point, multilinear as BLE reads its forecast (clipped)."""
        return field_point(self.F, self.ft, self.fp, self.fy, self.fx, float(t), float(p), float(y), float(x))

    # ------------------------------------------------------------------ in flight
    def observe(self, t: float, position, wind) -> None:
        """Assimilate one measured wind (u, v) at ``position`` (x m, y m, p Pa) and time t (s)."""
        x, y, p = _point(position, 3, "position")
        u, v = _point(wind, 2, "wind")
        if self.correction is not None:
            e = np.array([u, v]) - self.forecast_point(x, y, p, float(t))
            self.correction.add(x, y, p, float(t), e[0], e[1])

    def _window(self, x: float, y: float) -> tuple[slice, slice]:
        """(y, x) slices of the global node grid: +-window_km around (x, y), inside the grid."""
        n = self.xg.size
        m = min(int(round(self.window / self.h)), (n - 1) // 2)

        def span(c: float) -> slice:
            i = int(np.clip(round((c - self.xg[0]) / self.h), m, n - 1 - m))
            return slice(i - m, i + m + 1)

        return span(y), span(x)

    def _start_plan(self, T: float, x: float, y: float) -> _Plan:
        """A horizon DP starting at time T on the window around (x, y), no stage computed yet."""
        M = max(1, min(self.n_horizon, int(np.ceil((self.duration - T) / self.stage - 1e-9))))
        tm = T + np.arange(M + 1) * self.stage
        win = self._window(x, y)
        V_end = np.array(self._global_value(tm[-1])[:, win[0], win[1]], dtype=float)
        return _Plan(T=T, tm=tm, win=win, yg=self.yg[win[0]], xg=self.xg[win[1]], done=M, V=[V_end])

    def _advance_plan(self, plan: _Plan, n: int) -> None:
        """Compute the plan's next ``n`` stages backward (from its end), on the forecast corrected
        by what the GP knows now."""
        b = plan.done
        a = max(0, b - int(n))
        if a == b:
            return
        tm, yg, xg = plan.tm, plan.yg, plan.xg
        corr = None
        if self.correction is not None and getattr(self.correction, "n_points", 1) > 0:
            yc, xc = yg[:: self.coarse], xg[:: self.coarse]
            if xc[-1] != xg[-1]:
                yc, xc = np.append(yc, yg[-1]), np.append(xc, xg[-1])
            ts = tm[a:b]  # the correction at times <= coarse_time apart, linear between them
            te = np.linspace(ts[0], ts[-1], max(1, int(np.ceil((ts[-1] - ts[0]) / self.coarse_time - 1e-9)) + 1))
            c = self.correction.mean_grid(te, self.pg, yc, xc)  # (n_e, K, nyc, nxc, 2)
            c = np.tensordot(interp_matrix(te, ts), c, axes=(1, 0)) if te.size > 1 else np.repeat(c, ts.size, 0)
            Cy, Cx = interp_matrix(yc, yg), interp_matrix(xc, xg)
            c = np.tensordot(c, Cx, axes=(3, 1))  # (b - a, K, nyc, 2, nx)
            c = np.tensordot(c, Cy, axes=(2, 1))  # (b - a, K, 2, nx, ny)
            corr = np.ascontiguousarray(np.transpose(c, (0, 1, 4, 3, 2)))  # (b - a, K, ny, nx, 2)

        def wind_at(s: int) -> np.ndarray:
            w = self._forecast_nodes(float(tm[a + s]), plan.win)
            return w if corr is None else w + corr[s]

        V, _ = backward_values(
            wind_at,
            lambda s: self._rates(float(tm[a + s]) + 0.5 * self.stage),
            b - a,
            plan.V[0],
            self.pg,
            yg,
            xg,
            self.stage,
            self.radius,
            self.eps,
            p_ceil=self.ceiling,
            dtype=np.float64,
        )
        plan.V = [*V[:-1], *plan.V]
        plan.done = a
        self._n_stages += b - a

    def _install(self, plan: _Plan) -> None:
        self._advance_plan(plan, plan.done)
        self.local_ = np.stack(plan.V)
        self.local_axes_, self.window_ = (plan.yg, plan.xg), plan.win
        self.t_plan_ = plan.T
        self.n_replans_ += 1
        self._pending = None

    def _plan(self, t: float, x: float, y: float) -> None:
        """A whole horizon DP from now, at once."""
        self._install(self._start_plan(t, x, y))

    def _learn_ceiling(self, p: float) -> None:
        if self._prev is None:
            return
        p0, _, a = self._prev
        self.ceiling = min(self.ceiling, p)  # the balloon is here: reachable
        if a == UP and p > p0 - 2.0 and p < self.ceiling + 800.0:  # a vent that did not lower the pressure
            self.ceiling = max(p, self.pg[0])

    def _learn_pump(self, p: float, t: float) -> None:
        """After a pump step, the ratio of the pressure's rise rate to the table's at the step's pressure
        and mid-step sun (steps ending near the floor are skipped: BLE's safety layer turns a pump
        there into stay), clipped to [0.1, 10]."""
        if self.pump_memory is None or self._prev is None:
            return
        p0, t0, a = self._prev
        if a != DOWN or not t > t0 or p0 > self.p_floor - 300.0 or p > self.p_floor - 50.0:
            return
        _, down = self.rates.rates(np.array([p0]), self.sun_elevation_deg(0.5 * (t0 + t)))
        if not down[0] > 0:
            return
        self.pump_ratio_ = float((p - p0) / (t - t0) / down[0])
        self._pump = (float(np.log(np.clip(self.pump_ratio_, 0.1, 10.0))), float(t))

    def act(self, t: float, position, measured_wind=None) -> PressureCommand:
        """The action for the next step from the state at time t (s); ``measured_wind`` (u, v) at
        ``position`` now, or None (none yet, or given by ``observe``)."""
        if not hasattr(self, "V_"):
            raise PressureNavigatorError("act: call reset(forecast, ...) first")
        tic = time.perf_counter()
        self._n_stages = 0
        t = float(t)
        x, y, p = _point(position, 3, "position")
        if measured_wind is not None:
            self.observe(t, (x, y, p), measured_wind)
        self._learn_ceiling(p)
        self._learn_pump(p, t)
        due = self.local_ is None or t - self.t_plan_ >= self.replan - 1e-6
        edge = False
        if not due:  # the balloon nears the window's edge: replan around it, if the window can move
            yg, xg = self.local_axes_
            margin = 2 * self.h
            inside = xg[0] + margin <= x <= xg[-1] - margin and yg[0] + margin <= y <= yg[-1] - margin
            edge = not inside and self._window(x, y) != self.window_
        replanned = due or edge
        pending = self._pending
        if edge or (due and (pending is None or pending.T > t + 1e-6)):
            self._plan(t, x, y)  # at once (the first act, an edge, or acts too sparse to spread over)
        elif due and pending is not None:
            self._install(pending)  # the stages left: the plan's start, with the newest measurements
        elif self.spread > 1 and self._prev is not None:
            # a scheduled replan's DP is spread over the acts before it: tail stages first
            T = self.t_plan_ + self.replan
            dt_act = t - self._prev[1]
            if pending is None and dt_act > 0 and t + (self.spread - 1) * dt_act >= T - 1e-6:
                pending = self._pending = self._start_plan(T, x, y)
            if pending is not None:
                self._advance_plan(pending, int(np.ceil((len(pending.tm) - 1) / self.spread)))
        local = self.local_
        assert local is not None
        f = np.clip((t + self.stage - self.t_plan_) / self.stage, 0.0, local.shape[0] - 1.0)
        i = min(int(f), local.shape[0] - 2)
        Vn = (1.0 - (f - i)) * local[i] + (f - i) * local[i + 1]
        corr = self.correction

        def wind(pm: float) -> np.ndarray:
            w = self.forecast_point(x, y, pm, t)
            if corr is not None and getattr(corr, "n_points", 1) > 0:
                w = w + corr.mean_points(x, y, pm, t)[0]
            return w

        cache: dict[float, np.ndarray] = {}

        def uv(pm: float) -> np.ndarray:
            if pm not in cache:
                cache[pm] = wind(pm)
            return cache[pm]

        up, down = self.rates.rates(np.array([p]), self.sun_elevation_deg(t + 0.5 * self.stage))
        down = down * self.pump_factor(t)
        q = q_values(
            x, y, p, lambda pm: uv(pm)[0], lambda pm: uv(pm)[1], float(up[0]), float(down[0]), Vn,
            self.pg, *self.local_axes_, self.stage, self.radius, self.eps, p_ceil=self.ceiling,
        )  # fmt: skip
        order = (STAY, DOWN, UP)  # ties go to stay
        action = min(order, key=lambda a: (q[a], order.index(a)))
        self._prev = (p, t, action)
        return PressureCommand(
            action=action, q=q, replanned=replanned, solve_time_s=time.perf_counter() - tic, n_stages=self._n_stages
        )
