"""Small POD cases shared by the POD tests (a non-uniform grid, low-rank random snapshots)."""

from __future__ import annotations

import numpy as np

from romexp.data.grid import Grid

WEIGHTS = np.array([1.0, 1.0, 6.25])


def nonuniform_grid(nx=7, ny=6, nz=5) -> Grid:
    """Periodic x, y; non-periodic, non-uniform z (so the quadrature weights are not constant)."""
    z = 15e3 + 15e3 * np.linspace(0, 1, nz) ** 1.5
    return Grid(x=np.arange(nx) * 2e3, y=np.arange(ny) * 3e3, z=z, periodic=frozenset({"x", "y"}))


def quadrature(grid: Grid, weights=WEIGHTS) -> np.ndarray:
    return (np.asarray(weights)[:, None, None, None] * (grid.cell_volume / grid.volume)[None]).reshape(-1)


def random_snapshots(grid: Grid, m=40, rank=12, seed=0, noise=1e-3) -> np.ndarray:
    rng = np.random.default_rng(seed)
    shape = (3,) + grid.shape
    n = int(np.prod(shape))
    amp = 10.0 * 0.6 ** np.arange(rank)
    X = (rng.standard_normal((m, rank)) * amp) @ rng.standard_normal((rank, n))
    X += noise * rng.standard_normal((m, n)) + 5.0  # plus an offset: the mean must be removed
    return X.reshape((m,) + shape)
