"""Made-up worlds for the three-action navigators: a wind uniform in x, y and t whose u depends on
the pressure level only (``romexp.agent.pressure.forecast_from_grid`` layout)."""

from __future__ import annotations

import datetime as dt

import numpy as np
import xarray as xr

from romexp.agent.pressure import forecast_from_grid

START = dt.datetime(2024, 1, 1, 12, tzinfo=dt.UTC)
P = np.array([6000.0, 7000.0, 8000.0, 9000.0, 10000.0, 11000.0, 12000.0])


def world(u_of_p, hours=13) -> xr.Dataset:
    """A wind uniform in x, y, t with u depending on the pressure level only."""
    x = np.linspace(-600.0, 600.0, 13)
    t = np.arange(hours, dtype=float)
    u = np.broadcast_to(np.asarray(u_of_p, float)[None, None, :, None], (13, 13, P.size, t.size))
    return forecast_from_grid(u, np.zeros_like(u), x, x, P, t)
