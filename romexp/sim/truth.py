"""The true wind of the held-out span at any time and position.

Linear in time between snapshots (clamped to the span's ends), trilinear in space (clamped to
the grid box): v_true(x, t). Arrays are held as (time, component, z, y, x) in m/s.
``TrueWind(ds, components, forecast=True)`` reads the span's forecast (``forecast_u``, ...)
instead, interpolated the same way: the closed loop subtracts it to measure the forecast error.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from romexp.data.contract import forecast_fields, stack_velocity
from romexp.data.grid import Grid
from romexp.data.interp import TrilinearWeights


class TrueWind:
    def __init__(self, ds: xr.Dataset, components: tuple[str, ...], forecast: bool = False):
        self.grid = Grid.from_dataset(ds)
        self.components = components
        self.times = np.asarray(ds["time"].values, float)
        self.fields = forecast_fields(ds, components) if forecast else stack_velocity(ds, components)

    def bracket(self, t: float) -> tuple[int, int, float]:
        """(i, j, s): t lies between snapshots i and j = i + 1 at fraction s (clamped to the span)."""
        ts = self.times
        if t <= ts[0]:
            return 0, 0, 0.0
        if t >= ts[-1]:
            n = ts.size - 1
            return n, n, 0.0
        i = int(np.searchsorted(ts, t, side="right") - 1)
        return i, i + 1, (t - ts[i]) / (ts[i + 1] - ts[i])

    def field(self, t: float) -> np.ndarray:
        """The full field (component, z, y, x) at time t."""
        i, j, s = self.bracket(t)
        return self.fields[i] if s == 0.0 else (1 - s) * self.fields[i] + s * self.fields[j]

    def at(self, points: np.ndarray, t: float) -> np.ndarray:
        """Wind (p, n_comp) at positions (p, 3) and time t."""
        i, j, s = self.bracket(t)
        tw = TrilinearWeights.at(self.grid, points)
        vi = tw(self.fields[i])
        v = vi if s == 0.0 else (1 - s) * vi + s * tw(self.fields[j])
        return v.T

    def velocity3(self, points: np.ndarray, t: float) -> np.ndarray:
        """(p, 3) wind with w = 0 when the data have no vertical component."""
        v = self.at(points, t)
        out = np.zeros((v.shape[0], 3))
        for c, name in enumerate(self.components):
            out[:, "uvw".index(name)] = v[:, c]
        return out
