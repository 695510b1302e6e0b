"""Geometry of ERA5 pressure-level grids: altitudes of pressures, the local projection, cell volumes.

Projection: local equirectangular about (lat0, lon0) with R = 6371 km,
    x = R cos(lat0) (lon - lon0) pi/180,     y = R (lat - lat0) pi/180     (m).
Cell volumes: R^2 cos(lat) dlambda dphi dz with trapezoid widths (radians, m), the volumes of
the spherical cells of a shell of radius R.
Standard atmosphere: the ICAO layers (geopotential altitude, m) from 0 to 71 km.
"""

from __future__ import annotations

import numpy as np

from romexp.data.grid import trapezoid_widths

R_EARTH = 6371.0e3  # m, mean Earth radius (projection and cell volumes)
G0 = 9.80665  # m s-2, standard gravity (geopotential -> geopotential height)
R_D = 287.05  # J kg-1 K-1, dry air gas constant (omega -> w)

# ICAO standard atmosphere layers: base geopotential altitude (m), base temperature (K),
# lapse rate (K/m), base pressure (Pa). Valid to 71 km (about 0.04 hPa).
_ISA_LAYERS = (
    (0.0, 288.15, -0.0065, 101325.0),
    (11000.0, 216.65, 0.0, 22632.06),
    (20000.0, 216.65, 0.001, 5474.889),
    (32000.0, 228.65, 0.0028, 868.0187),
    (47000.0, 270.65, 0.0, 110.9063),
    (51000.0, 270.65, -0.0028, 66.93887),
    (71000.0, 214.65, -0.002, 3.956420),
)
_ISA_R = 287.05287  # J kg-1 K-1 (R* / M0 of the ICAO definition)


def standard_atmosphere_altitude(p_pa) -> np.ndarray:
    """Geopotential altitude (m) of pressures (Pa) in the ICAO standard atmosphere (0 to 71 km)."""
    p = np.atleast_1d(np.asarray(p_pa, dtype=float))
    if np.any(~np.isfinite(p)) or np.any(p <= _ISA_LAYERS[-1][3]) or np.any(p > 1.2e5):
        raise ValueError(
            f"pressures {p.tolist()} Pa outside the standard atmosphere's range ({_ISA_LAYERS[-1][3]:g} Pa, 120000 Pa]"
        )
    out = np.empty_like(p)
    for i, pi in enumerate(p):
        k = max(j for j, layer in enumerate(_ISA_LAYERS) if pi <= layer[3] or j == 0)
        hb, tb, lapse, pb = _ISA_LAYERS[k]
        if lapse == 0.0:
            out[i] = hb - _ISA_R * tb / G0 * np.log(pi / pb)
        else:
            out[i] = hb + tb / lapse * ((pi / pb) ** (-lapse * _ISA_R / G0) - 1.0)
    return out


def standard_atmosphere_pressure(z_m) -> np.ndarray:
    """Pressure (Pa) at geopotential altitudes (m) in the ICAO standard atmosphere: the inverse of
    ``standard_atmosphere_altitude`` (0 to 71 km)."""
    z = np.atleast_1d(np.asarray(z_m, dtype=float))
    if np.any(~np.isfinite(z)) or np.any(z < -1000.0) or np.any(z >= 71000.0):
        raise ValueError(f"altitudes {z.tolist()} m outside the standard atmosphere's range [-1000, 71000) m")
    out = np.empty_like(z)
    for i, zi in enumerate(z):
        hb, tb, lapse, pb = next(layer for layer in reversed(_ISA_LAYERS) if zi >= layer[0] or layer[0] == 0.0)
        if lapse == 0.0:
            out[i] = pb * np.exp(-G0 * (zi - hb) / (_ISA_R * tb))
        else:
            out[i] = pb * (1.0 + lapse * (zi - hb) / tb) ** (-G0 / (lapse * _ISA_R))
    return out


def standard_atmosphere_dpdz(z_m) -> np.ndarray:
    """dp/dz (Pa/m, negative) at geopotential altitudes (m) in the ICAO standard atmosphere:
    hydrostatic, -p(z) g / (R T(z)), T linear in each layer (0 to 71 km)."""
    z = np.atleast_1d(np.asarray(z_m, dtype=float))
    p = standard_atmosphere_pressure(z)
    t = np.empty_like(z)
    for i, zi in enumerate(z):
        hb, tb, lapse, _pb = next(layer for layer in reversed(_ISA_LAYERS) if zi >= layer[0] or layer[0] == 0.0)
        t[i] = tb + lapse * (zi - hb)
    return -p * G0 / (_ISA_R * t)


def project(lat, lon, lat0: float, lon0: float) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) in m of (lat, lon) in degrees: local equirectangular about (lat0, lon0)."""
    x = R_EARTH * np.cos(np.deg2rad(lat0)) * np.deg2rad(np.asarray(lon, float) - lon0)
    y = R_EARTH * np.deg2rad(np.asarray(lat, float) - lat0)
    return x, y


def cell_volumes(lat: np.ndarray, lon: np.ndarray, alt: np.ndarray) -> np.ndarray:
    """R^2 cos(lat) dlambda dphi dz (m3), trapezoid widths; lat, lon in degrees, alt in m; (z, y, x)."""
    wphi = trapezoid_widths(np.deg2rad(lat), periodic=False)
    wlam = trapezoid_widths(np.deg2rad(lon), periodic=False)
    wz = trapezoid_widths(alt, periodic=False)
    horiz = R_EARTH**2 * (np.cos(np.deg2rad(lat)) * wphi)[:, None] * wlam[None, :]
    return wz[:, None, None] * horiz[None]


def omega_to_w(omega: np.ndarray, temperature: np.ndarray, p_pa: np.ndarray) -> np.ndarray:
    """Upward wind (m/s) from pressure velocity omega (Pa/s), hydrostatic: w = -omega R_d T / (p g).

    Arrays (time, level, ...) with ``p_pa`` (level,) in Pa.
    """
    p = np.asarray(p_pa, float).reshape((1, -1) + (1,) * (np.ndim(omega) - 2))
    return -np.asarray(omega, float) * R_D * np.asarray(temperature, float) / (p * G0)
