"""A hand-made forecast/truth pair with known error (shared by the forecast tests).

forecast f(t) = fbar + Psi c(t) (smooth, rotating), error e(t) = Phi_e a(t) (+ off-basis noise),
truth = f + e; forecasts re-issued every ``every`` snapshots (``forecast_issue``).
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from helpers.models import rotating_rom, smooth_orthonormal_basis


def forecast_dataset(
    grid,
    n: int = 10,
    dt_s: float = 3600.0,
    every: int = 4,
    seed: int = 0,
    error_scale: float = 1.0,
    noise: float = 0.0,
    symmetric: bool = False,
    components=("u", "v"),
) -> xr.Dataset:
    rng = np.random.default_rng(seed)
    fb = smooth_orthonormal_basis(grid, r=4, seed=7, components=components)
    c = rotating_rom(fb, period_h=10.0).forecast(3.0 * np.sqrt(fb.energies), dt_s, n - 1)
    F = fb.reconstruct(c)
    eb = smooth_orthonormal_basis(grid, r=3, seed=11 + seed, components=components, mean_speed=0.0)
    lead = np.arange(n) % every
    a = error_scale * (0.3 + 0.2 * lead)[:, None] * rng.standard_normal((n, 3))
    if symmetric:  # the second half mirrors the first: the error has zero temporal mean exactly
        half = n // 2
        a[half : 2 * half] = -a[:half]
    E = eb.reconstruct(a) - eb.mean
    if noise:
        E = E + noise * rng.standard_normal(E.shape)
    V = F + E
    t = np.arange(n) * dt_s
    dims = ("time", "z", "y", "x")
    data = {}
    for i, comp in enumerate(components):
        data[comp] = (dims, V[:, i], {"units": "m s-1"})
        data[f"forecast_{comp}"] = (dims, F[:, i], {"units": "m s-1"})
    issue = (np.arange(n) // every) * every * dt_s
    return xr.Dataset(
        data,
        coords={
            "time": ("time", t, {"units": "s"}),
            "forecast_issue": ("time", issue),
            "z": ("z", grid.z),
            "y": ("y", grid.y),
            "x": ("x", grid.x),
        },
        attrs={"forecast_issue_time": 0.0},
    )


def perfect(ds: xr.Dataset) -> xr.Dataset:
    """The same span with truth == forecast."""
    out = ds.copy(deep=True)
    for c in ("u", "v", "w"):
        if c in out:
            out[c].values[:] = out[f"forecast_{c}"].values
    return out
