"""Coordinate, unit and array conventions of romexp, stated once.

Space
    x east, y north, z up (altitude), all in metres. Built-in data put the horizontal
    origin at the domain centre; ERA5 data are projected to local east/north metres
    around the centre of the requested box (see ``romexp.data.era5``).
Horizontal frames (ERA5-layout data: latitude/longitude in degrees)
    romexp's frame is the local equirectangular projection about (lat0, lon0), the box's centre
    (or the training data's ``lat0``/``lon0`` attributes): x = R cos(lat0) (lon - lon0),
    y = R (lat - lat0), angles in radians, R = 6371 km (``romexp.data.era5_geometry.project``),
    i.e. 111.195 km per degree. The strato set and BLE state their grid in their own km, the same
    projection with 111.32 km per degree (``STRATO_KM_PER_DEGREE``; the set's grid is +-500 km
    every 50 km in those km): a position in those km is 1.00112 times romexp's (0.11 %, 560 m at
    500 km). A navigator given ``km_per_degree=111.32`` takes positions in those km
    (``romexp.agent.Navigator``); ``romexp.sim.pressure_balloon`` works in them.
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
    an external simulator passes t in s, positions east/north of its station in m (or km; in the
    data's frame, or in a frame of ``km_per_degree`` km per degree) and the altitude in m (or the
    pressure in hPa, ICAO standard atmosphere), winds in m/s; they are converted to the frame
    above once, in ``Navigator.act`` (``romexp.agent.navigator``). The actuator's rates come back
    in m/s (up positive) or as the pressure's rate in Pa/s or hPa/min (``actuator_limits``).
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
STRATO_KM_PER_DEGREE = 111.32  # km per degree of the strato set's and BLE's own x/y km (Horizontal frames)
HOUR = 3600.0
MINUTE = 60.0
