"""A gridded wind read at one point: multilinear in (time, pressure, y, x), clamped at the axes' ends.

The read of a forecast or a truth field that BLE does (it clips at its grid's faces), used by the
pressure navigator's planner (``romexp.planners.pressure_dp``) and by romexp's pressure-balloon
simulator (``romexp.sim.pressure_balloon``); compiled because both call it every step.
"""

from __future__ import annotations

import numpy as np

from romexp.kernels._jit import njit


@njit
def _bracket(ax, q):
    """(i, w): q between ax[i] and ax[i + 1] (ascending ax), clamped at its ends (w in [0, 1])."""
    n = ax.size
    if q <= ax[0]:
        return 0, 0.0
    if q >= ax[n - 1]:
        return n - 2, 1.0
    i = np.searchsorted(ax, q, side="right") - 1
    return i, (q - ax[i]) / (ax[i + 1] - ax[i])


@njit
def field_point(F, ft, fp, fy, fx, t, p, y, x):
    """(2,) multilinear value of ``F`` (time, p, y, x, 2) at one point, clamped at the axes' ends:
    ``grid_wind`` at a single node, without building interpolation matrices."""
    it, wt = _bracket(ft, t)
    ip, wp = _bracket(fp, p)
    iy, wy = _bracket(fy, y)
    ix, wx = _bracket(fx, x)
    out = np.zeros(2)
    for a in range(2):
        ca = wt if a else 1.0 - wt
        for b in range(2):
            cb = ca * (wp if b else 1.0 - wp)
            for c in range(2):
                cc = cb * (wy if c else 1.0 - wy)
                for d in range(2):
                    cd = cc * (wx if d else 1.0 - wx)
                    if cd != 0.0:
                        out[0] += cd * F[it + a, ip + b, iy + c, ix + d, 0]
                        out[1] += cd * F[it + a, ip + b, iy + c, ix + d, 1]
    return out
