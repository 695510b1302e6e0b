"""The sun and a solar-powered balloon's vertical rates in pressure.

``solar_elevation_deg(lat, lon, when)``: the sun's elevation above the horizon (degrees) at
``when`` (UTC ``datetime``, naive = UTC, or seconds since the Unix epoch), vectorised, by the
NOAA / Spencer (1971) formulas: the declination and the equation of time as Fourier series of
the fractional year (about 0.1 deg from the full ephemeris), no refraction. Tested against
noon and midnight at the equinoxes and solstices and against BLE's own solar calculator.

``PressureRates``: how fast a superpressure balloon changes pressure when it vents (goes up,
pressure falls) or pumps (goes down, pressure rises), in Pa/s, by pressure and by the sun's
elevation: pumping costs battery, so at high pressure it is 3-10 times slower at night
(``romexp/data/ble_rate_table.json``: medians measured in BLE 1.0.1's balloon physics over 48
episodes by pressure bin x elevation bin, night < -5 deg, twilight, low sun < 20 deg, high sun;
see ``romexp.ble``). Between pressure bins the rates are interpolated linearly at the bin
centres (held beyond the outer centres); the elevation bins are taken as they are.
"""

from __future__ import annotations

import datetime as dt
import json
from pathlib import Path

import numpy as np

from romexp.sim.actuator import ActuatorError

PACKAGE_DIR = Path(__file__).resolve().parents[1]
DEFAULT_RATES = PACKAGE_DIR / "data" / "ble_rate_table.json"
_EPOCH = dt.datetime(1970, 1, 1, tzinfo=dt.UTC)


def unix_seconds(when) -> np.ndarray:
    """Seconds since 1970-01-01 UTC of a datetime (naive = UTC), an array of them, or numbers."""
    if isinstance(when, dt.datetime):
        w = when if when.tzinfo is not None else when.replace(tzinfo=dt.UTC)
        return np.asarray((w - _EPOCH).total_seconds(), float)
    a = np.asarray(when)
    if a.dtype.kind == "M":
        return a.astype("datetime64[ns]").astype(np.int64) / 1e9
    if a.dtype == object:
        return np.vectorize(lambda w: float(unix_seconds(w)))(a)
    return a.astype(float)


def solar_elevation_deg(lat_deg, lon_deg, when) -> np.ndarray:
    """Elevation of the sun's centre (deg) seen from (lat, lon) at ``when`` (module docstring)."""
    s = unix_seconds(when)
    day = np.floor(s / 86400.0)
    frac_day = s / 86400.0 - day
    # day of the year (0-based) and the fractional year gamma (rad), from the date of each instant
    days = (day.astype("int64")).astype("datetime64[D]")
    year_start = days.astype("datetime64[Y]").astype("datetime64[D]")
    doy = (days - year_start).astype(float)
    n_days = ((year_start.astype("datetime64[Y]") + 1).astype("datetime64[D]") - year_start).astype(float)
    g = 2.0 * np.pi / n_days * (doy + frac_day - 0.5)
    eqtime = 229.18 * (
        0.000075 + 0.001868 * np.cos(g) - 0.032077 * np.sin(g) - 0.014615 * np.cos(2 * g) - 0.040849 * np.sin(2 * g)
    )  # minutes
    decl = (
        0.006918
        - 0.399912 * np.cos(g)
        + 0.070257 * np.sin(g)
        - 0.006758 * np.cos(2 * g)
        + 0.000907 * np.sin(2 * g)
        - 0.002697 * np.cos(3 * g)
        + 0.00148 * np.sin(3 * g)
    )
    true_solar_min = frac_day * 1440.0 + eqtime + 4.0 * np.asarray(lon_deg, float)
    hour_angle = np.deg2rad(true_solar_min / 4.0 - 180.0)
    lat = np.deg2rad(np.asarray(lat_deg, float))
    cos_zen = np.sin(lat) * np.sin(decl) + np.cos(lat) * np.cos(decl) * np.cos(hour_angle)
    return 90.0 - np.rad2deg(np.arccos(np.clip(cos_zen, -1.0, 1.0)))


class PressureRates:
    """Vent (up) and pump (down) rates |dp/dt| in Pa/s by pressure and sun elevation (module docstring).

    path: a JSON file with ``p_edges`` (Pa, ascending), ``el_edges`` (deg, ascending) and ``up``,
    ``down`` (n_el x n_p medians, Pa/s); the default is the BLE balloon's table shipped with romexp.
    scale: multiplies both rates (a sensitivity knob).
    """

    def __init__(self, path: str | Path | None = None, scale: float = 1.0):
        p = Path(path) if path is not None else DEFAULT_RATES
        if not p.is_file():
            raise ActuatorError(
                f"rates.path={str(path)!r}: no such file; give a JSON rate table or null for the default"
            )
        if not (isinstance(scale, (int, float)) and np.isfinite(scale) and scale > 0):
            raise ActuatorError(f"rates.scale={scale!r}: must be a positive number")
        d = json.loads(p.read_text())
        try:
            self.p_edges = np.asarray(d["p_edges"], float)
            self.el_edges = np.asarray(d["el_edges"], float)
            self.up = np.asarray(d["up"], float) * scale
            self.down = np.asarray(d["down"], float) * scale
        except KeyError as exc:
            raise ActuatorError(
                f"rates.path={str(p)!r}: missing key {exc}; expected p_edges, el_edges, up, down"
            ) from exc
        shape = (self.el_edges.size - 1, self.p_edges.size - 1)
        if self.up.shape != shape or self.down.shape != shape or np.any(self.up < 0) or np.any(self.down < 0):
            raise ActuatorError(f"rates.path={str(p)!r}: up and down must be non-negative arrays of shape {shape}")
        self.p_centres = 0.5 * (self.p_edges[1:] + self.p_edges[:-1])
        q = d.get("ceiling_quantiles_0_10_50_90_100")
        self.ceiling_quantiles = None if q is None else np.asarray(q, float)  # the balloons' ceilings (Pa)
        self.path, self.scale = p, float(scale)

    def elevation_bin(self, elevation_deg) -> np.ndarray:
        e = np.asarray(elevation_deg, float)
        return np.clip(np.searchsorted(self.el_edges, e, side="right") - 1, 0, self.el_edges.size - 2)

    def rates(self, pressure_pa, elevation_deg) -> tuple[np.ndarray, np.ndarray]:
        """(up, down) |dp/dt| (Pa/s) at the pressures for the sun elevation(s), broadcast together."""
        p, e = np.broadcast_arrays(np.asarray(pressure_pa, float), np.asarray(elevation_deg, float))
        b = self.elevation_bin(e)
        up, down = np.empty(p.shape), np.empty(p.shape)
        for k in np.unique(b):
            m = b == k
            up[m] = np.interp(p[m], self.p_centres, self.up[k])
            down[m] = np.interp(p[m], self.p_centres, self.down[k])
        return up, down

    def __repr__(self) -> str:
        return f"PressureRates({str(self.path)!r}, scale={self.scale:g})"
