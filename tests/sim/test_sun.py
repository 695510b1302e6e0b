"""The sun's elevation and the balloon's pressure rates by pressure x sun."""

from __future__ import annotations

import datetime as dt
import json

import numpy as np
import pytest

from romexp.sim.actuator import ActuatorError
from romexp.sim.sun import DEFAULT_RATES, PressureRates, solar_elevation_deg, unix_seconds

UTC = dt.UTC


def test_unix_seconds_of_datetimes_and_time_zones():
    assert float(unix_seconds(dt.datetime(1970, 1, 2))) == 86400.0
    aware = dt.datetime(2024, 1, 1, 12, tzinfo=dt.timezone(dt.timedelta(hours=2)))  # = 10:00 UTC
    assert float(unix_seconds(aware)) == float(unix_seconds(dt.datetime(2024, 1, 1, 10)))
    a = np.array(["2024-01-01T10:00"], dtype="datetime64[s]")
    assert float(unix_seconds(a)[0]) == float(unix_seconds(dt.datetime(2024, 1, 1, 10)))


@pytest.mark.parametrize(
    ("when", "lat", "expected", "tol"),
    [
        # equinox, local solar noon at the equator: the sun near the zenith (declination ~0)
        (dt.datetime(2024, 3, 20, 12, 7), 0.0, 90.0, 0.8),
        # June solstice noon on the tropic of Cancer; December solstice noon on Capricorn
        (dt.datetime(2024, 6, 20, 12, 2), 23.44, 90.0, 0.6),
        (dt.datetime(2024, 12, 21, 11, 58), -23.44, 90.0, 0.6),
        # solstice noon at 60 N: 90 - 60 + 23.44; midnight at the equator: about -90
        (dt.datetime(2024, 6, 20, 12, 2), 60.0, 53.44, 0.5),
        (dt.datetime(2024, 3, 20, 0, 7), 0.0, -90.0, 0.8),
    ],
)
def test_elevation_at_noon_and_midnight(when, lat, expected, tol):
    assert float(solar_elevation_deg(lat, 0.0, when)) == pytest.approx(expected, abs=tol)


def test_longitude_is_local_time():
    """15 deg of longitude east is one hour earlier in UTC for the same sun (to the equation of time's drift)."""
    t = dt.datetime(2024, 1, 10, 14, 30)
    a = solar_elevation_deg(45.0, 0.0, t)
    b = solar_elevation_deg(45.0, 15.0, t - dt.timedelta(hours=1))
    assert float(a) == pytest.approx(float(b), abs=0.02)


def test_elevation_vectorised_and_daily_cycle():
    t0 = unix_seconds(dt.datetime(2024, 1, 1))
    s = t0 + np.arange(0, 86400, 600.0)
    e = solar_elevation_deg(49.0, -81.0, s)
    assert e.shape == s.shape
    # January at 49 N: noon elevation about 90 - 49 - 23 = 18 deg, nights below -60
    assert e.max() == pytest.approx(90 - 49 - 23.0, abs=1.0)
    assert e.min() < -60
    # the maximum is near 12:00 local solar time = 17:24 UTC at 81 W
    assert abs(s[np.argmax(e)] - t0 - (12 + 81 / 15) * 3600) < 1800


def test_rates_at_bin_centres_and_between():
    r = PressureRates()
    table = json.loads(DEFAULT_RATES.read_text())
    c = 0.5 * (np.array(table["p_edges"][1:]) + np.array(table["p_edges"][:-1]))
    up, down = r.rates(c, -30.0)  # night: the first elevation bin
    np.testing.assert_allclose(up, table["up"][0])
    np.testing.assert_allclose(down, table["down"][0])
    up, down = r.rates(c, 45.0)  # high sun: the last bin
    np.testing.assert_allclose(down, table["down"][3])
    mid = 0.5 * (c[3] + c[4])
    _, d = r.rates(mid, 45.0)
    assert float(d) == pytest.approx(0.5 * (table["down"][3][3] + table["down"][3][4]))
    # the battery: pumping at 11 kPa is several times slower at night than by day
    _, d_night = r.rates(11000.0, -30.0)
    _, d_day = r.rates(11000.0, 45.0)
    assert float(d_night) * 3 < float(d_day)


def test_rates_scale_and_bad_tables(tmp_path):
    r2 = PressureRates(scale=2.0)
    u1, d1 = PressureRates().rates(8000.0, 10.0)
    u2, d2 = r2.rates(8000.0, 10.0)
    assert float(u2) == pytest.approx(2 * float(u1)) and float(d2) == pytest.approx(2 * float(d1))
    with pytest.raises(ActuatorError, match=r"rates\.path"):
        PressureRates(tmp_path / "none.json")
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"p_edges": [1, 2], "el_edges": [0, 1]}))
    with pytest.raises(ActuatorError, match="missing key 'up'"):
        PressureRates(bad)
    with pytest.raises(ActuatorError, match=r"rates\.scale"):
        PressureRates(scale=0)
