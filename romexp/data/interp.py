"""Trilinear interpolation of gridded fields at scattered positions.

``TrilinearWeights`` computes, once per set of positions, the 8 corner indices and weights
of each position in the (z, y, x) grid; applying them to any field on that grid is then a
gather and a weighted sum, so the same positions can sample many fields (modes, truth at
several times) cheaply. Positions outside the grid's box are clamped to its faces.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from romexp.data.grid import Grid


def _axis_weights(c: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    q = np.clip(q, c[0], c[-1])
    i = np.clip(np.searchsorted(c, q, side="right") - 1, 0, c.size - 2)
    t = (q - c[i]) / (c[i + 1] - c[i])
    return i, t


def corners(ix, iy, iz, tx, ty, tz, ny: int, nx: int) -> tuple[list, list]:
    """The 8 corner indices into the flattened (z, y, x) grid and their weights, from the lower
    cell indices and fractional offsets per axis (scalars or arrays alike), in a fixed order."""
    idx, wts = [], []
    for dz in (0, 1):
        wz = tz if dz else 1 - tz
        for dy in (0, 1):
            wy = ty if dy else 1 - ty
            for dx in (0, 1):
                wx = tx if dx else 1 - tx
                idx.append(((iz + dz) * ny + (iy + dy)) * nx + (ix + dx))
                wts.append(wz * wy * wx)
    return idx, wts


@dataclass(frozen=True, eq=False)
class TrilinearWeights:
    """Corner indices (p, 8) into the flattened (z, y, x) grid and their weights (p, 8)."""

    index: np.ndarray
    weight: np.ndarray

    @classmethod
    def at(cls, grid: Grid, points: np.ndarray) -> TrilinearWeights:
        p = np.atleast_2d(np.asarray(points, dtype=float))
        ix, tx = _axis_weights(grid.x, p[:, 0])
        iy, ty = _axis_weights(grid.y, p[:, 1])
        iz, tz = _axis_weights(grid.z, p[:, 2])
        idx, wts = corners(ix, iy, iz, tx, ty, tz, grid.y.size, grid.x.size)
        return cls(index=np.stack(idx, axis=1), weight=np.stack(wts, axis=1))

    def __call__(self, field: np.ndarray) -> np.ndarray:
        """Sample ``field`` (..., z, y, x) at the positions: result (..., p)."""
        flat = field.reshape(*field.shape[:-3], int(np.prod(field.shape[-3:])))
        return np.einsum("...pk,pk->...p", flat[..., self.index], self.weight)
