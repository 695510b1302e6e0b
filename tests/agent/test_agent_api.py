"""The agent API items of issue 17 a BLE controller needed: fit on every episode, dt bound by the
navigator's needs only, the actuator's limits in the caller's units and a duty fraction, positions
in the forecast file's own km."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from helpers.era5_files import write_era5
from helpers.forecast_case import forecast_dataset
from helpers.models import small_grid
from romexp.agent import ActuatorLimits, Duty, Navigator, NavigatorError
from romexp.conventions import STRATO_KM_PER_DEGREE
from romexp.data.era5_geometry import R_EARTH, project
from romexp.errors import ConfigError, RomexpError
from romexp.estimators import EKFEstimator
from romexp.planners.baselines import GreedyPlanner
from romexp.planners.dp_forward import ForwardDPPlanner
from romexp.rom.anchored import ForecastAnchored
from romexp.rom.ar1 import DampedPersistence
from romexp.sim import Scenario
from romexp.sim.actuator import RateTable
from romexp.sim.loop import planning_context

OFFSETS = (1.0, 2.0, 4.0)  # the forecast's u error of each fake episode: forecast = truth + offset
HOURS = tuple(range(4))


def _error(ds: xr.Dataset, off: float) -> xr.Dataset:
    """forecast = truth + off in u, plus two patterns whose mean over the episode's hours is zero
    (so the error's mean is -off in u and 0 in v exactly, and it has more than one mode)."""
    ph = 2 * np.pi * ds["valid_time"].dt.hour / len(HOURS)
    a, b = ds["latitude"] - ds["latitude"].mean(), ds["longitude"] - ds["longitude"].mean()
    return ds.assign(u=ds["u"] + off + 0.5 * np.sin(ph) * a, v=ds["v"] + 0.3 * np.cos(ph) * b)


def _fake_strato(folder: Path, lat=None, lon=None) -> Path:
    """A strato-like set of three episodes (truth/forecast pairs), the forecast's u error -OFFSETS[i] on average."""
    folder.mkdir(parents=True, exist_ok=True)
    kw = {} if lat is None else {"lat": lat, "lon": lon}
    for i, (d, off) in enumerate(zip(("2024-01-01", "2024-01-04", "2024-01-07"), OFFSETS)):
        tag = d.replace("-", "")
        common = dict(dates=(d,), hours=HOURS, seed=i, variables=("u", "v", "z"), pack=False, **kw)
        write_era5(folder / f"truth_{tag}.nc", **common)
        write_era5(folder / f"forecast_{tag}.nc", mutate=lambda ds, off=off: _error(ds, off), **common)
    return folder


BASE = [
    "data=strato",
    "flow_model=forecast_pod",
    "flow_model.error_model.n_modes=2",
    "planner=greedy",
    "planner.horizon_h=1",
    "scenario.dt_min=20",
]


# ------------------------------------------------------------------ 1. fit on every episode
def test_from_config_fits_on_every_episode(tmp_path):
    d = _fake_strato(tmp_path / "strato")
    over = [*BASE, f"data.dir={d}"]
    nav = Navigator.from_config(over, fit_on="all").fit()
    tr = nav.train_
    assert tr.attrs["dates"] == "2024-01-01,2024-01-04,2024-01-07"
    np.testing.assert_array_equal(tr["segment"].values, np.repeat([0, 1, 2], len(HOURS)))  # one segment each
    # the model's error mean (truth - forecast = -offset, the same everywhere) is that of all three episodes
    iu = list(nav.flow_model.basis_.components).index("u")
    ebar_u = nav.flow_model.basis_.mean[iu]
    np.testing.assert_allclose(ebar_u, -np.mean(OFFSETS), atol=1e-4)
    assert nav.flow_model.train_coeffs_.shape[0] == 3 * len(HOURS)
    # the closed loop's split still holds out its test episode (here the last): two episodes seen
    held = Navigator.from_config([*over, "data.test_episode=2"]).fit()
    assert held.fit_on == "train" and held.train_.attrs["dates"] == "2024-01-01,2024-01-04"
    np.testing.assert_allclose(held.flow_model.basis_.mean[iu], -np.mean(OFFSETS[:2]), atol=1e-4)
    # the default test episode (10) does not exist in a set of 3: only fit_on="all" can do without it
    with pytest.raises(RomexpError, match=r"data\.test_episode=10: episode index out of range"):
        Navigator.from_config(over).fit()


def test_fit_on_bad_values_are_one_line(tmp_path):
    with pytest.raises(NavigatorError, match=r"^fit_on='everything': must be 'train' .* or 'all'"):
        Navigator.from_config(BASE[1:], fit_on="everything")
    with pytest.raises(NavigatorError, match=r"^fit_on='all': data \(.*NavierStokesSource\) is no set of episodes"):
        Navigator.from_config(BASE[1:], fit_on="all")


# ------------------------------------------------------------------ 2. dt: the navigator's needs only
@pytest.fixture(scope="module")
def model():
    grid = small_grid()
    train = forecast_dataset(grid, n=24, seed=1)
    test = forecast_dataset(grid, n=8, seed=2, noise=0.2)
    return grid, test, ForecastAnchored(DampedPersistence(n_modes=3)).fit(train)


def test_dt_is_not_bound_by_the_closed_loops_duration():
    # 47 h is no multiple of 9 min (a closed loop refuses it); the navigator needs 3 h = 20 steps only
    with pytest.raises(RomexpError, match=r"scenario\.duration_h=47.*whole multiple of dt_min=9"):
        Scenario(duration_h=47, dt_min=9)
    over = ["planner=greedy", "planner.horizon_h=3", "scenario.dt_min=9", "scenario.duration_h=47"]
    nav = Navigator.from_config(over)
    assert nav.dt_s == 540.0 and nav.n_steps == 20
    assert nav.config_.scenario.duration_h == 47  # the config is the user's, as composed
    with pytest.raises(NavigatorError, match=r"^scenario\.dt_min=9: planner\.horizon_h=1\.0 must be a positive whole"):
        Navigator.from_config(["planner=greedy", "planner.horizon_h=1", "scenario.dt_min=9"])
    with pytest.raises(
        NavigatorError, match=r"^planner\.stage_min=60: must be a whole number of steps of scenario\.dt_min=9 \(9 min\)"
    ):
        Navigator.from_config(["planner=dp_forward", "planner.horizon_h=3", "scenario.dt_min=9"])
    nav = Navigator.from_config(["planner=dp_forward", "planner.horizon_h=3", "planner.stage_min=27"] + over[2:])
    assert nav.n_steps == 20


def test_stage_min_must_be_whole_steps(model):
    _grid, test, m = model
    fc = xr.Dataset({c: test[f"forecast_{c}"] for c in ("u", "v")})
    for stage in (30.0, 10.0):  # 1.5 steps, half a step
        with pytest.raises(
            NavigatorError, match=rf"^planner\.stage_min={stage:g}: must be a whole number of steps of dt_s=1200"
        ):
            Navigator(m, EKFEstimator(), ForwardDPPlanner(horizon_h=2.0, stage_min=stage, n_alt=5), dt_s=1200.0)
    # the planner itself refuses it too (main's check: no silent rounding)
    planner = ForwardDPPlanner(horizon_h=2.0, stage_min=30.0, n_alt=5)
    sc = Scenario(duration_h=2.0, dt_min=20.0, u_max_mps=5.0, start_alt_km=21.0, n_sensors=0)
    with pytest.raises(ConfigError, match=r"planner\.stage_min=30: must be a whole number of sampling steps of 20 min"):
        planner.setup(planning_context(m, sc, planner.horizon_steps(sc.dt)))
    # 40 min = 2 steps of 20 min: stages of two steps over the 6-step horizon
    nav = Navigator(m, EKFEstimator(), ForwardDPPlanner(horizon_h=2.0, stage_min=40.0, n_alt=5), dt_s=1200.0)
    nav.reset(fc, alt_limits=(16e3, 29e3))
    assert nav.planner.stages_ == [(0, 2), (2, 2), (4, 2)]
    cmd = nav.act(0.0, (-100e3, 50e3, 21e3), (5.0, -2.0))
    assert np.isfinite(cmd.u_mps) and cmd.plan.shape == (6,)


# ------------------------------------------------------------------ 3. actuator limits, duty
ISA_R, G0, T11, P11 = 287.05287, 9.80665, 216.65, 22632.06  # ICAO: the isothermal layer 11-20 km


def _dpdz(z: float) -> float:
    """dp/dz (Pa/m) in the isothermal layer, analytically: -p g / (R T), p = p11 exp(-g (z - 11 km) / (R T))."""
    return -P11 * math.exp(-G0 * (z - 11e3) / (ISA_R * T11)) * G0 / (ISA_R * T11)


@pytest.fixture
def table(tmp_path) -> RateTable:
    f = tmp_path / "rates.csv"
    f.write_text("# a tiny table\naltitude_km,climb_mps,sink_mps\n15,1.0,2.0\n19,3.0,4.0\n")
    return RateTable(str(f))


def test_actuator_limits_in_the_callers_units(model, table):
    _grid, _test, m = model
    nav = Navigator(m, EKFEstimator(), GreedyPlanner(horizon_h=1.0), actuator=table, dt_s=1200.0)
    # at 17 km, half-way: climb 2 m/s, sink 3 m/s
    assert nav.actuator_limits(17e3) == ActuatorLimits(down=-3.0, up=2.0, units="m/s")
    pa_s = nav.actuator_limits(17e3, "Pa/s")
    assert pa_s.down == pytest.approx(-3.0 * _dpdz(17e3), rel=1e-12) and pa_s.down > 0  # sinking: p rises
    assert pa_s.up == pytest.approx(2.0 * _dpdz(17e3), rel=1e-12) and pa_s.up < 0
    hpa_min = nav.actuator_limits(17e3, "hPa/min")
    assert hpa_min.down == pytest.approx(-3.0 * _dpdz(17e3) * 60 / 100, rel=1e-12)
    assert hpa_min.up == pytest.approx(2.0 * _dpdz(17e3) * 0.6, rel=1e-12)
    p17 = P11 * math.exp(-G0 * 6e3 / (ISA_R * T11)) / 100.0  # hPa (88.5)
    assert hpa_min.down == pytest.approx(3.0 * 60.0 * p17 / (ISA_R * T11 / G0), rel=1e-12)  # 3 m/s over H = R T / g
    assert nav.actuator_limits(16e3) == ActuatorLimits(down=-2.5, up=1.5, units="m/s")
    # the altitude as a pressure (hPa), as the navigator's altitude unit says
    nav_p = Navigator(m, EKFEstimator(), GreedyPlanner(horizon_h=1.0), actuator=table, dt_s=1200.0, altitude="hPa")
    lim = nav_p.actuator_limits(p17, "hPa/min")
    assert lim.down == pytest.approx(hpa_min.down, rel=1e-9) and lim.up == pytest.approx(hpa_min.up, rel=1e-9)
    # no actuator given: Symmetric(u_max_mps)
    sym = Navigator(m, EKFEstimator(), GreedyPlanner(horizon_h=1.0), dt_s=1200.0, u_max_mps=2.5)
    assert sym.actuator_limits(25e3) == ActuatorLimits(down=-2.5, up=2.5, units="m/s")
    with pytest.raises(NavigatorError, match=r"^units='ft/s': must be one of \['m/s', 'Pa/s', 'hPa/min'\]"):
        nav.actuator_limits(17e3, "ft/s")
    with pytest.raises(NavigatorError, match=r"^alt=nan: must be a finite number \(the altitude in m\)"):
        nav.actuator_limits(float("nan"))


def test_duty_fraction_for_a_three_action_simulator(model, table):
    _grid, test, m = model
    nav = Navigator(m, EKFEstimator(), GreedyPlanner(horizon_h=1.0), actuator=table, dt_s=1200.0)
    assert nav.duty(1.0, 17e3) == Duty(action=2, fraction=0.5)  # climb 2 m/s: up half the step
    assert nav.duty(-1.5, 17e3) == Duty(action=0, fraction=0.5)  # sink 3 m/s
    assert nav.duty(-0.3, 17e3) == Duty(0, pytest.approx(0.1))
    assert nav.duty(0.75, 16e3) == Duty(2, pytest.approx(0.5))  # climb 1.5 m/s at 16 km
    assert nav.duty(0.0, 17e3) == Duty(1, 1.0)
    assert nav.duty(5.0, 17e3) == Duty(2, 1.0) and nav.duty(-9.0, 17e3) == Duty(0, 1.0)  # saturated
    with pytest.raises(NavigatorError, match=r"^u_mps='up': must be a finite number \(m/s, up positive\)"):
        nav.duty("up", 17e3)
    # a command of act, flown as a duty cycle, has act's mean speed over the step
    fc = xr.Dataset({c: test[f"forecast_{c}"] for c in ("u", "v")})
    nav.reset(fc, alt_limits=(15.5e3, 18.5e3))
    p = np.array([-100e3, 50e3, 17.5e3])
    cmd = nav.act(0.0, p, (5.0, -2.0))
    d = nav.duty(cmd.u_mps, p[2])
    lim = nav.actuator_limits(p[2])
    rate = {0: lim.down, 1: 0.0, 2: lim.up}[d.action]
    assert d.fraction * rate == pytest.approx(cmd.u_mps, abs=1e-12)


# ------------------------------------------------------------------ 4. the file's own km
def test_positions_in_the_files_own_km_map_to_the_grid_points(tmp_path):
    lat0, lon0 = 49.0, -81.0
    km = np.arange(-150.0, 151.0, 50.0)  # the file's grid in its own km: 111.32 km per degree
    lat = tuple(lat0 + km[::-1] / STRATO_KM_PER_DEGREE)  # north to south
    lon = tuple(lon0 + km / (STRATO_KM_PER_DEGREE * math.cos(math.radians(lat0))))
    d = _fake_strato(tmp_path / "strato", lat=lat, lon=lon)
    over = ["data=strato", f"data.dir={d}", "flow_model=forecast", "planner=greedy", "planner.horizon_h=1"]
    over += ["scenario.dt_min=20", "scenario.radius_km=20"]
    forecast = xr.open_dataset(d / "forecast_20240101.nc")
    nav = Navigator.from_config(over, fit_on="all", position_units="km", km_per_degree=STRATO_KM_PER_DEGREE).fit()
    nav.reset(forecast, station=(50.0, -100.0), t_end=3 * 3600.0)
    grid = nav.flow_model.basis_.grid
    gx, gy = project(np.array(lat), np.array(lon), lat0, lon0)
    np.testing.assert_allclose(grid.x, gx, atol=1e-6)  # the model's grid: the lat/lon projected (R = 6371 km)
    np.testing.assert_allclose(grid.y, gy[::-1], atol=1e-6)
    assert nav.station_ == pytest.approx([grid.x[4], grid.y[1]], abs=1e-6)  # (50, -100) file km: a node
    alt = float(grid.z[2])
    for j, i in ((0, 0), (6, 2), (1, 5)):  # nodes (x_km[j], y_km[i]) of the file, east/north of the station
        rel = (km[j] - 50.0, km[i] + 100.0, alt)
        np.testing.assert_allclose(nav.position_m(rel), [grid.x[j], grid.y[i], alt], atol=1e-6)
        # the forecast the navigator holds there is the file's value at that node's lat/lon
        x, y, _ = nav.position_m(rel)
        u = float(nav.forecast_["forecast_u"].interp(time=3600.0, z=alt, y=y, x=x))
        sel = dict(valid_time=np.datetime64("2024-01-01T01:00"), latitude=lat[::-1][i], longitude=lon[j])
        file_u = float(forecast["u"].sel(sel, method="nearest").sel(pressure_level=30.0))  # grid.z[2]: 30 hPa
        assert u == pytest.approx(file_u, abs=1e-4)
    # the data's own frame (the default) is off by the 0.11 % between 111.32 and 111.195 km per degree
    own = Navigator(nav.flow_model, EKFEstimator(), GreedyPlanner(horizon_h=1.0), dt_s=1200.0, position_units="km")
    own.reset(forecast, station=(50.0, -100.0), t_end=3 * 3600.0)
    off = own.position_m((km[6] - 50.0, km[0] + 100.0, alt))[:2] - [grid.x[6], grid.y[0]]
    projection_km_per_degree = R_EARTH * math.pi / 180.0 / 1e3  # 111.195
    assert projection_km_per_degree == pytest.approx(111.195, abs=1e-3)
    expected = np.hypot(150e3, 150e3) * (1.0 - projection_km_per_degree / STRATO_KM_PER_DEGREE)  # 238 m
    assert np.hypot(*off) == pytest.approx(expected, rel=1e-9)
    with pytest.raises(NavigatorError, match=r"^km_per_degree=0: must be a positive number"):
        Navigator.from_config(over, km_per_degree=0)
