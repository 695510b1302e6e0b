"""romexp.agent: the navigator driven by an external loop is romexp's closed loop, in any units."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from scipy.optimize import brentq

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "sim"))  # the forecast test case

from helpers.forecast_case import forecast_dataset
from helpers.models import small_grid
from romexp.agent import Command, ForecastError, Navigator, NavigatorError
from romexp.data.contract import FlowData
from romexp.data.era5_geometry import R_EARTH, standard_atmosphere_altitude
from romexp.estimators import EKFEstimator
from romexp.planners.baselines import GreedyPlanner
from romexp.planners.dp import DPPlanner
from romexp.planners.dp_forward import ForwardDPPlanner
from romexp.planners.sqp import SQPPlanner
from romexp.rom.anchored import ForecastAnchored
from romexp.rom.ar1 import DampedPersistence
from romexp.rom.persistence import Persistence
from romexp.sim import Scenario, run_closed_loop
from romexp.sim.actuator import Symmetric
from romexp.sim.backends import rk4_agent
from romexp.sim.truth import TrueWind

TESTS = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def case():
    grid = small_grid()
    train = forecast_dataset(grid, n=24, seed=1)
    test = forecast_dataset(grid, n=8, seed=2, noise=0.2)
    model = ForecastAnchored(DampedPersistence(n_modes=3)).fit(train)
    return grid, train, test, model


def _forecast_only(ds: xr.Dataset) -> xr.Dataset:
    """The contract layout a user has: the forecast as u, v (no truth)."""
    return xr.Dataset({c: ds[f"forecast_{c}"] for c in ("u", "v")})


def test_ten_line_external_loop(case):
    """The loop of docs/agent.md: an external simulator advecting a point in a truth Dataset with xarray."""
    _grid, _train, truth, model = case
    nav = Navigator(model, EKFEstimator(), GreedyPlanner(horizon_h=1.0), dt_s=1200.0, noise_mps=0.3)
    nav.reset(_forecast_only(truth), station=(0.0, 0.0), alt_limits=(16e3, 29e3), t_end=4 * 3600.0)
    rng, p, dt, us = np.random.default_rng(0), np.array([-100e3, 50e3, 21e3]), 1200.0, []
    for k in range(12):
        w = truth[["u", "v"]].interp(time=k * dt, z=p[2], y=p[1], x=p[0])
        meas = np.array([float(w.u), float(w.v)]) + 0.3 * rng.standard_normal(2)
        cmd = nav.act(k * dt, p, meas)
        p = p + dt * np.array([float(w.u), float(w.v), cmd.u_mps])
        us.append(cmd.u_mps)
    assert isinstance(cmd, Command) and cmd.index is None and cmd.plan.shape == (3,)
    assert np.all(np.abs(us) <= 1.0 + 1e-12) and np.ptp(us) > 0  # within |u| <= u_max, and steering
    assert np.all(np.isfinite(nav.a_hat_)) and np.linalg.norm(nav.a_hat_) > 0  # the error was estimated
    # the planner's wind at t = 0 is the forecast plus the error model's correction, on the planning basis
    fc = TrueWind(truth, ("u", "v"), forecast=True)
    assert nav.pbasis_.max_error_mps <= 1e-3
    np.testing.assert_allclose(
        nav.pbasis_.basis.reconstruct(nav.pbasis_.coeffs(0.0, dt, np.zeros((1, 3)))[0]),
        fc.field(0.0) + model.basis_.mean,
        atol=2e-3,
    )


def _external(
    nav: Navigator, test: xr.Dataset, sc: Scenario, grid, seed: int, km_hpa: bool = False, station=(0.0, 0.0)
):
    """run_closed_loop's physics outside romexp's loop: same truth, dt, RK4, noise draws; the
    navigator is told the position east/north of ``station`` (m), in km and hPa if ``km_hpa``."""
    truth = TrueWind(test, ("u", "v"))
    rng = np.random.default_rng(seed)
    x, us, xs = sc.start(grid), [], []
    for k in range(sc.n_steps):
        t = float(test["time"][0]) + k * sc.dt
        meas = truth.at(x[None], t)[0] + sc.noise_mps * rng.standard_normal(2)
        rel = x[:2] - np.asarray(station)
        pos = (rel[0] / 1e3, rel[1] / 1e3, _pressure_hpa(x[2])) if km_hpa else (rel[0], rel[1], x[2])
        cmd = nav.act(t, pos, meas)
        if cmd.index is not None:
            assert nav.actuator_.commands(x[2])[cmd.index] == pytest.approx(cmd.u_mps, abs=1e-12)
        us.append(cmd.u_mps)
        xs.append(x)
        x = rk4_agent(
            lambda q, s: truth.velocity3(q[None], s)[0],
            x,
            cmd.u_mps,
            t,
            sc.dt,
            sc.substeps,
            grid.z[0],
            grid.z[-1],
            False,
        )
    return np.array(us), np.array(xs)


def _pressure_hpa(z: float) -> float:
    """The inverse of the ISA altitude (a second method: root finding), hPa."""
    return brentq(lambda p: standard_atmosphere_altitude(p * 100.0)[0] - z, 1.0, 1000.0, xtol=1e-13, rtol=1e-15)


class Recording:
    """A planner wrapper that keeps what the planner was given at every call."""

    def __init__(self, inner):
        self.inner, self.horizon_h, self.seen = inner, inner.horizon_h, []

    def setup(self, context):
        self.context = context
        self.inner.setup(context)

    def plan(self, x0, t, coeffs):
        self.seen.append((np.array(x0), t, np.array(coeffs)))
        return self.inner.plan(x0, t, coeffs)


PLANNERS = {
    "dp": lambda: DPPlanner(horizon_h=2.0, n_alt=9),
    "dp_forward": lambda: ForwardDPPlanner(horizon_h=2.0, n_alt=9, stage_min=40.0),
    "greedy": lambda: GreedyPlanner(horizon_h=2.0),
    "sqp": lambda: SQPPlanner(horizon_h=2.0),
}


@pytest.mark.parametrize(
    "model_kind, planner, discrete",
    [
        ("anchored", "dp", False),
        ("anchored", "dp", True),
        ("anchored", "sqp", False),
        ("anchored", "dp_forward", True),
        ("not_anchored", "dp", False),
        ("forecast_only", "greedy", False),
    ],
)
def test_commands_equal_run_closed_loop(case, model_kind, planner, discrete):
    """Same truth, dt, RK4 and noise draws, the agent the only sensor: the navigator driven from
    outside gives run_closed_loop's applied u and the planner gets the same inputs, step by step."""
    grid, train, test, model = case
    actuator = Symmetric(5.0, discrete=discrete)
    sc = Scenario(
        duration_h=4.0,
        dt_min=20.0,
        u_max_mps=5.0,
        start_km=(-100.0, 50.0),
        start_alt_km=21.0,
        n_sensors=0,
        agent_is_sensor=True,
        noise_mps=0.3,
        actuator=actuator,
    )
    data = FlowData(train, test)
    if model_kind == "not_anchored":  # the measurement minus the model's mean, on its own basis
        data = FlowData(train.drop_vars(["forecast_u", "forecast_v"]), test)
        model = Persistence(n_modes=4).fit(data.train)
    elif model_kind == "forecast_only":  # no error modes: no estimation at all
        model = ForecastAnchored(None).fit(train)
    loop_planner, nav_planner = Recording(PLANNERS[planner]()), Recording(PLANNERS[planner]())
    ref = run_closed_loop(data, model, EKFEstimator(), loop_planner, sc, seed=3)
    nav = Navigator(model, EKFEstimator(), nav_planner, actuator=actuator, dt_s=sc.dt, noise_mps=0.3)
    nav.reset(None if model_kind == "not_anchored" else test, t_end=4 * 3600.0)
    assert nav_planner.context.basis.n_modes == loop_planner.context.basis.n_modes
    us, xs = _external(nav, test, sc, grid, seed=3)
    assert np.ptp(ref.u) > 1.0  # the commands vary: the comparison is not between constants
    # SQP stops at a tolerance, so it turns the round-off of the measurement ((truth + noise) -
    # forecast here, (truth - forecast) + noise in the loop) into ~1e-7 m/s differences of u
    # (as between the loop's own tabulated and direct truths); DP and greedy pass round-off on.
    tol = 1e-5 if planner == "sqp" else 1e-9
    np.testing.assert_allclose(us, ref.u, rtol=tol, atol=tol)
    np.testing.assert_allclose(xs, ref.x[:-1], rtol=tol, atol=1e-6 if tol < 1e-6 else 1.0)
    n_same = len(loop_planner.seen) if planner != "sqp" else 2  # before SQP's differences move x
    for (xa, ta, ca), (xb, tb, cb) in list(zip(loop_planner.seen, nav_planner.seen))[:n_same]:
        assert ta == tb
        np.testing.assert_allclose(xb, xa, rtol=1e-12, atol=1e-6)
        np.testing.assert_allclose(cb, ca, rtol=1e-10, atol=1e-10)


def test_km_and_hpa_give_the_same_commands(case):
    grid, _train, test, model = case
    sc = Scenario(
        duration_h=2.0,
        dt_min=20.0,
        u_max_mps=5.0,
        start_km=(-100.0, 50.0),
        start_alt_km=21.0,
        n_sensors=0,
        noise_mps=0.3,
        actuator=Symmetric(5.0),
    )
    z_band = (16e3, 29e3)
    runs = []
    for km_hpa in (False, True):
        nav = Navigator(
            model,
            EKFEstimator(),
            DPPlanner(horizon_h=2.0, n_alt=9),
            actuator=Symmetric(5.0),
            dt_s=sc.dt,
            noise_mps=0.3,
            position_units="km" if km_hpa else "m",
            altitude="hPa" if km_hpa else "m",
        )
        band = tuple(_pressure_hpa(z) for z in z_band) if km_hpa else z_band  # (high, low) pressure: any order
        nav.reset(test, station=(20.0, -10.0) if km_hpa else (20e3, -10e3), alt_limits=band)
        assert nav.band_ == pytest.approx(z_band, abs=1e-6)
        runs.append(_external(nav, test, sc, grid, seed=4, km_hpa=km_hpa, station=(20e3, -10e3)))
    np.testing.assert_allclose(runs[1][0], runs[0][0], rtol=1e-8, atol=1e-8)
    assert np.ptp(runs[0][0]) > 0.5


def test_regridded_and_era5_forecasts_give_the_same_commands(case):
    grid, _train, test, model = case
    sc = Scenario(
        duration_h=2.0,
        dt_min=20.0,
        u_max_mps=5.0,
        start_km=(-100.0, 50.0),
        start_alt_km=21.0,
        n_sensors=0,
        noise_mps=0.3,
        actuator=Symmetric(5.0),
    )
    fc = _forecast_only(test)
    fine = fc.interp(
        x=np.linspace(-562.5e3, 562.5e3, 19), y=np.linspace(-500e3, 500e3, 17), kwargs={"fill_value": "extrapolate"}
    )  # nodes include the model's: exact back
    lat0, lon0 = 49.0, -81.0
    p_hpa = np.array([_pressure_hpa(z) for z in grid.z])
    era5 = xr.Dataset(
        {
            c: (
                ("valid_time", "pressure_level", "latitude", "longitude"),
                fc[c].values[:, ::-1, ::-1, :],
                {"units": "m s**-1"},
            )
            for c in ("u", "v")
        },
        coords={
            "valid_time": np.datetime64("2024-01-01T00:00") + fc["time"].values.astype("timedelta64[s]"),
            "pressure_level": ("pressure_level", p_hpa[::-1], {"units": "hPa"}),
            "latitude": lat0 + np.rad2deg(grid.y[::-1] / R_EARTH),  # north to south, as the CDS
            "longitude": lon0 + np.rad2deg(grid.x / (R_EARTH * np.cos(np.deg2rad(lat0)))),
        },
    )
    out = []
    for f in (fc, fine, era5):
        nav = Navigator(
            model, EKFEstimator(), DPPlanner(horizon_h=2.0, n_alt=9), actuator=Symmetric(5.0), dt_s=sc.dt, noise_mps=0.3
        )
        nav.reset(f)
        np.testing.assert_allclose(nav.forecast_["forecast_u"].values, test["forecast_u"].values, atol=1e-9)
        out.append(_external(nav, test, sc, grid, seed=5)[0])
    np.testing.assert_allclose(out[1], out[0], rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(out[2], out[0], rtol=1e-8, atol=1e-8)


def test_bad_input_names_the_argument(case):
    grid, _train, test, model = case
    fc = _forecast_only(test)

    def nav(**kw):
        return Navigator(model, EKFEstimator(), GreedyPlanner(horizon_h=1.0), dt_s=1200.0, **kw)

    small = _forecast_only(forecast_dataset(small_grid(half_km=300.0), n=8, seed=2))
    with pytest.raises(ForecastError, match=r"forecast: covers x \[-300, 300\] km but the model's grid needs"):
        nav().reset(small)
    with pytest.raises(ForecastError, match=r"forecast: covers times \[0, 25200\] s but the episode needs"):
        nav().reset(fc, t_end=10 * 3600.0)
    with pytest.raises(ForecastError, match=r"forecast: coordinate 'x' has units 'km'; expected m"):
        nav().reset(fc.assign_coords(x=("x", grid.x / 1e3, {"units": "km"})))
    with pytest.raises(ForecastError, match=r"forecast: variable 'u' has units 'km/h'; expected m/s"):
        nav().reset(fc.assign(u=fc["u"].assign_attrs(units="km/h")))
    with pytest.raises(ForecastError, match=r"forecast: variable 'v' missing"):
        nav().reset(fc[["u"]])
    with pytest.raises(NavigatorError, match=r"reset: forecast=None, but the flow model is anchored"):
        nav().reset(None)
    with pytest.raises(NavigatorError, match=r"alt_limits=\(10000.0, 20000.0\)"):
        nav().reset(fc, alt_limits=(10e3, 20e3))
    with pytest.raises(NavigatorError, match=r"position_units='ft'"):
        nav(position_units="ft")
    with pytest.raises(NavigatorError, match=r"dt_s=700: planner.horizon_h=1.0 must be a positive whole multiple"):
        Navigator(model, EKFEstimator(), GreedyPlanner(horizon_h=1.0), dt_s=700.0)
    n = nav().reset(fc)
    with pytest.raises(NavigatorError, match=r"position=\(1.0, 2.0\): must be 3 finite numbers"):
        n.act(0.0, (1.0, 2.0), (1.0, 0.0))
    with pytest.raises(NavigatorError, match=r"measured_wind=.*must be 2 or 3 finite numbers"):
        n.act(0.0, (0.0, 0.0, 21e3), (np.nan, 0.0))
    with pytest.raises(NavigatorError, match=r"act: call reset"):
        nav().act(0.0, (0.0, 0.0, 21e3), (1.0, 0.0))


def test_from_config_builds_the_same_components(case):
    _grid, train, test, _model = case
    nav = Navigator.from_config(
        [
            "flow_model=forecast_pod",
            "flow_model.error_model.n_modes=3",
            "planner=greedy",
            "planner.horizon_h=1",
            "scenario.dt_min=20",
            "scenario/actuator=symmetric_discrete",
        ]
    )
    assert isinstance(nav.flow_model, ForecastAnchored) and isinstance(nav.planner, GreedyPlanner)
    assert nav.dt_s == 1200.0 and nav.n_steps == 3 and nav.actuator.discrete
    nav.fit(train).reset(_forecast_only(test))
    cmd = nav.act(0.0, (-100e3, 50e3, 21e3), (5.0, -2.0))
    assert cmd.index in (0, 1, 2) and cmd.u_mps == pytest.approx([-1.0, 0.0, 1.0][cmd.index])
    from hydra.core.global_hydra import GlobalHydra

    assert not GlobalHydra.instance().is_initialized()  # no Hydra state left behind


@pytest.mark.cli
def test_act_path_imports_neither_hydra_nor_mlflow(tmp_path):
    code = f"""
import sys
sys.path[:0] = [{str(TESTS)!r}, {str(TESTS / "sim")!r}]
import numpy as np
from helpers.models import small_grid
from helpers.forecast_case import forecast_dataset
from romexp.agent import Navigator
from romexp.estimators import EKFEstimator
from romexp.planners.baselines import GreedyPlanner
from romexp.rom.anchored import ForecastAnchored
from romexp.rom.ar1 import DampedPersistence
g = small_grid(nx=5, ny=5, nz=4)
model = ForecastAnchored(DampedPersistence(n_modes=2))
nav = Navigator(model, EKFEstimator(), GreedyPlanner(horizon_h=1.0), dt_s=1800.0)
nav.fit(forecast_dataset(g, n=12, seed=1)).reset(forecast_dataset(g, n=6, seed=2))
for k in range(3):
    nav.act(k * 1800.0, (0.0, 0.0, 20e3), (3.0, 1.0))
print(sorted(m for m in sys.modules if m.split('.')[0] in ('hydra', 'mlflow', 'omegaconf')))
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "[]"


def test_era5_forecast_with_time_zone_aware_times(case):
    """BLE's forecast times carry a time zone: the same instants give the same forecast as naive UTC."""
    import datetime as dt

    from romexp.agent.forecast import seconds_since_first

    grid, _train, test, model = case
    fc = _forecast_only(test)
    p_hpa = np.array([_pressure_hpa(z) for z in grid.z])
    naive = np.datetime64("2024-01-01T00:00") + fc["time"].values.astype("timedelta64[s]")
    tz = dt.timezone(dt.timedelta(hours=5))
    aware = [dt.datetime(2024, 1, 1, 5, tzinfo=tz) + dt.timedelta(seconds=float(s)) for s in fc["time"].values]
    out = []
    for times in (naive, np.array(aware, dtype=object)):
        era5 = xr.Dataset(
            {
                c: (("valid_time", "pressure_level", "latitude", "longitude"), fc[c].values[:, ::-1, ::-1, :])
                for c in "uv"
            },
            coords={
                "valid_time": times,
                "pressure_level": ("pressure_level", p_hpa[::-1], {"units": "hPa"}),
                "latitude": 49.0 + np.rad2deg(grid.y[::-1] / R_EARTH),
                "longitude": -81.0 + np.rad2deg(grid.x / (R_EARTH * np.cos(np.deg2rad(49.0)))),
            },
        )
        nav = Navigator(model, EKFEstimator(), DPPlanner(horizon_h=2.0, n_alt=9), dt_s=1200.0)
        nav.reset(era5)
        out.append(nav.forecast_["forecast_u"].values)
    np.testing.assert_array_equal(out[0], out[1])
    np.testing.assert_array_equal(seconds_since_first(np.array(aware, dtype=object)), fc["time"].values)
    with pytest.raises(ForecastError, match="neither datetimes nor seconds"):
        seconds_since_first(np.array(["a", "b"], dtype=object))


@pytest.mark.parametrize("estimator", ["ekf", "ukf", "gp"])
def test_no_measurement_yet_and_observe_between_acts(case, estimator):
    """act(..., None) predicts only; observe() keeps measurements for the next act, each at its own place:
    observing then acting with None is acting with the measurement, and extra measurements move the estimate."""
    from romexp.estimators import GPCorrection, UKFEstimator

    _grid, _train, truth, model = case
    make = {"ekf": EKFEstimator, "ukf": UKFEstimator, "gp": GPCorrection}[estimator]

    def nav():
        n = Navigator(model, make(), GreedyPlanner(horizon_h=1.0), dt_s=1200.0, noise_mps=0.3)
        return n.reset(_forecast_only(truth), alt_limits=(16e3, 29e3), t_end=4 * 3600.0)

    p, q = np.array([-100e3, 50e3, 21e3]), np.array([-90e3, 40e3, 20e3])
    w = np.array([12.0, -3.0])
    a, b, c = nav(), nav(), nav()
    first = a.act(0.0, p, None)  # the first step: nothing measured
    assert np.all(np.isfinite(a.a_hat_)) and first.success in (True, False)
    b.act(0.0, p, None)
    c.act(0.0, p, None)
    cmd_a = a.act(1200.0, p, w)
    b.observe(1200.0, p, w)
    cmd_b = b.act(1200.0, p, None)
    np.testing.assert_array_equal(a.a_hat_, b.a_hat_)
    assert cmd_a.u_mps == cmd_b.u_mps
    c.observe(600.0, q, w + 1.0)  # taken earlier and elsewhere
    c.act(1200.0, p, w)
    assert not np.allclose(c.a_hat_, a.a_hat_)
    with pytest.raises(NavigatorError, match="None when nothing was measured"):
        a.observe(1300.0, p, (np.nan, 0.0))


def test_band_outside_the_rate_table_names_alt_limits_in_the_callers_units(case):
    from romexp.data.era5_geometry import standard_atmosphere_pressure
    from romexp.sim.actuator import RateTable

    _grid, _train, truth, model = case
    z = np.array([0.0, 5000.0, 11000.0, 15000.0, 20000.0, 25000.0, 32000.0, 50000.0])
    np.testing.assert_allclose(standard_atmosphere_altitude(standard_atmosphere_pressure(z)), z, atol=1e-6)
    nav = Navigator(model, EKFEstimator(), GreedyPlanner(horizon_h=1.0), dt_s=1200.0, altitude="hPa")
    table = RateTable()  # 14.9-19.7 km
    with pytest.raises(NavigatorError, match=r"alt_limits=\(40\.0, 110\.0\) \(hPa\).*covers \[5.*, 1.*\] hPa"):
        nav.reset(_forecast_only(truth), alt_limits=(40.0, 110.0), actuator=table, t_end=3600.0)
