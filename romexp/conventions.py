"""Coordinate, unit and array conventions of romexp, stated once.

Space
    x east, y north, z up (altitude), all in metres. Built-in data put the horizontal
    origin at the domain centre; ERA5 data are projected to local east/north metres
    around the centre of the requested box (see ``romexp.data.era5``).
Time
    seconds. A dataset's ``time`` coordinate is seconds since its ``t0`` attribute
    (an ISO date string when the data are real, otherwise the start of the simulation).
Velocity
    (u, v, w) in m/s along (x, y, z): u eastward, v northward, w upward.
Arrays
    gridded fields are ordered (time, z, y, x); a stack of velocity components is
    (component, z, y, x) with components in the order ``COMPONENTS``; a position is
    the vector (x, y, z) in metres.
Navigator inputs (``romexp.agent``)
    an external simulator passes t in s, positions east/north of its station in m (or km) and
    the altitude in m (or the pressure in hPa, ICAO standard atmosphere), winds in m/s; they
    are converted to the frame above once, in ``Navigator.act`` (``romexp.agent.navigator``).
Pressure navigator (``romexp.agent.pressure``, the BLE bridge ``romexp.ble``)
    a three-action balloon's state is (x, y, p): x east and y north of the station in m, the
    pressure p in Pa; t in s since the episode's start, its date and time given once to
    ``reset`` (UTC); rates of pressure in Pa/s (down = pump = p rising, up = vent = p falling).
    BLE's km and its time-zone-aware datetimes are converted once, in ``romexp.ble.controller``.
Config
    names that are not SI carry their unit: ``*_km``, ``*_h``, ``*_min``, ``*_mps``
    (m/s) is SI but kept explicit for speeds. They are converted to SI when a component
    is built and never again inside numerics.
"""

from __future__ import annotations

COMPONENTS: tuple[str, ...] = ("u", "v", "w")
HORIZONTAL: tuple[str, ...] = ("u", "v")
DIMS: tuple[str, ...] = ("time", "z", "y", "x")
SPATIAL_DIMS: tuple[str, ...] = ("z", "y", "x")

KM = 1000.0
HOUR = 3600.0
MINUTE = 60.0
