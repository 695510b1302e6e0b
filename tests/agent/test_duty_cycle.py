"""romexp.agent.Navigator flown as a three-action balloon (romexp.agent.duty_cycle), in romexp's
own simulator on made-up worlds: the SQP preset experiment=ble_sqp."""

from __future__ import annotations

import numpy as np
import pytest

from helpers.pressure_world import START, P, world
from romexp.agent.duty_cycle import DutyCycleNavigator, contract_forecast
from romexp.agent.navigator import STAY
from romexp.agent.simple import StayController
from romexp.ble.controller import NavigatorController
from romexp.ble.runner import build_navigator, navigator_config
from romexp.data.era5_geometry import standard_atmosphere_altitude
from romexp.errors import NavigatorError
from romexp.sim import pressure_balloon as pb


@pytest.fixture(scope="module")
def sqp_config() -> dict:
    return navigator_config(["experiment=ble_sqp"])


def episode(fc):
    return {"forecast": fc, "truth": fc, "start": START, "lat_deg": 0.0, "lon_deg": 0.0}


LIMITS = {"p_floor_pa": 11900.0, "p_low_pa": 11800.0}


def test_contract_forecast_is_the_same_wind_on_altitude():
    fc = world(np.arange(P.size, dtype=float))  # u = level index, by pressure
    ds = contract_forecast(fc)
    np.testing.assert_allclose(ds.z.values, standard_atmosphere_altitude(P[::-1]))
    assert np.all(np.diff(ds.z.values) > 0)
    for k, p in enumerate(P):  # the value at each pressure is at that pressure's altitude
        iz = int(np.argmin(np.abs(ds.z.values - standard_atmosphere_altitude([p])[0])))
        np.testing.assert_array_equal(ds.u.values[:, iz], fc.u.sel(pressure=p).values)
        np.testing.assert_array_equal(ds.forecast_u.values[:, iz], float(k))
    assert tuple(ds.u.dims) == ("time", "z", "y", "x")


def test_sqp_takes_the_layer_that_blows_home_and_commands_are_duty_cycles(sqp_config):
    fc = world([5.0, 5.0, 5.0, 0.0, -8.0, -8.0, -8.0])  # home below 10 kPa (the lower layers)
    nav = build_navigator(sqp_config)
    cmds = []
    act = nav.act

    def recording_act(t, position, measured_wind=None):
        c = act(t, position, measured_wind)
        cmds.append((float(t), float(position[2]), c))
        return c

    nav.act = recording_act  # type: ignore[method-assign]
    start = (150.0, 0.0, 9500.0)
    r = pb.run_episode(NavigatorController(nav), episode(fc), start, 6000.0, max_steps=240, **LIMITS)
    stay = pb.run_episode(StayController(), episode(fc), start, 6000.0, max_steps=240, **LIMITS)
    assert r["actions_down_stay_up"][0] > 0  # it went down, into the layer that blows home
    assert r["twr50"] > stay["twr50"] + 0.15 and r["final_dist_km"] < 50.0
    k = nav.steps_per_command
    assert k == 4 and nav.n_replans_ == 240 // k and nav.n_failed_ == 0
    for i in range(0, len(cmds), k):  # a command every k steps, flown as (action, fraction)
        _, p, first = cmds[i]
        assert first.new and not any(c.new for _, _, c in cmds[i + 1 : i + k])
        duty = nav.nav.duty(first.u_mps, p / 100.0)
        n_on = k if duty.action == STAY else round(duty.fraction * k)
        assert [c.action for _, _, c in cmds[i : i + k]] == [duty.action] * n_on + [STAY] * (k - n_on)
        assert first.fraction == pytest.approx(duty.fraction)


def test_bad_navigator_settings_name_the_field(sqp_config):
    inner = build_navigator(sqp_config).nav
    with pytest.raises(NavigatorError, match=r"navigator\.dt_s=720: must be a whole number"):
        DutyCycleNavigator(inner, step_s=200.0)
    inner.altitude = "m"
    with pytest.raises(NavigatorError, match="altitude='m'"):
        DutyCycleNavigator(inner)
    with pytest.raises(NavigatorError, match=r"must be a romexp\.agent\.Navigator"):
        DutyCycleNavigator(object())  # type: ignore[arg-type]
