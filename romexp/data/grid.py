"""The spatial grid of a flow dataset: quadrature weights and derivatives.

Inner product (paper eq. HilbProd, with per-component weights c_i):
    <f, g> = sum_i c_i * integral f_i(x) g_i(x) dV  ~=  sum_i c_i * sum_cells f_i g_i * dV_cell
``dV_cell`` is the ``cell_volume`` of the dataset when given, else the product of 1-D
trapezoid widths (uniform spacing on periodic axes). c_i defaults to 1 (the paper's inner
product); the built-in generator sets c_w = (Lx/Lz)^2 so that its anisotropically scaled
fields keep the pressure term orthogonal to divergence-free modes (``romexp.data.synthetic``).

Derivatives along an axis are spectral (FFT) on periodic uniform axes and second-order
finite differences that are exact for quadratics on non-uniform axes otherwise.
Fields are arrays whose last three axes are (z, y, x).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import xarray as xr

AXIS = {"z": -3, "y": -2, "x": -1}


def trapezoid_widths(c: np.ndarray, periodic: bool) -> np.ndarray:
    """1-D quadrature widths (m) of the points ``c`` (trapezoid rule; uniform if periodic)."""
    c = np.asarray(c, dtype=float)
    if periodic:
        return np.full(c.size, c[1] - c[0])
    w = np.empty(c.size)
    d = np.diff(c)
    w[0], w[-1] = d[0] / 2, d[-1] / 2
    w[1:-1] = (d[:-1] + d[1:]) / 2
    return w


@dataclass(frozen=True, eq=False)
class Grid:
    """Coordinates (m), periodicity and quadrature weights of a (z, y, x) grid."""

    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    periodic: frozenset = field(default_factory=frozenset)
    # None: trapezoid weights, filled in by __post_init__, so an instance always holds an array
    cell_volume: np.ndarray = None  # type: ignore[assignment]

    def __post_init__(self) -> None:
        if self.cell_volume is None:
            wz = trapezoid_widths(self.z, "z" in self.periodic)
            wy = trapezoid_widths(self.y, "y" in self.periodic)
            wx = trapezoid_widths(self.x, "x" in self.periodic)
            object.__setattr__(self, "cell_volume", wz[:, None, None] * wy[None, :, None] * wx[None, None, :])

    @classmethod
    def from_dataset(cls, ds: xr.Dataset) -> Grid:
        periodic = frozenset(str(ds.attrs.get("periodic", "")).split())
        # without a cell_volume variable the trapezoid weights are used (__post_init__)
        vol = {"cell_volume": np.asarray(ds["cell_volume"].values, dtype=float)} if "cell_volume" in ds else {}
        return cls(
            x=np.asarray(ds["x"].values, float),
            y=np.asarray(ds["y"].values, float),
            z=np.asarray(ds["z"].values, float),
            periodic=periodic,
            **vol,
        )

    @property
    def shape(self) -> tuple[int, int, int]:
        return (self.z.size, self.y.size, self.x.size)

    @property
    def volume(self) -> float:
        return float(self.cell_volume.sum())

    def coord(self, dim: str) -> np.ndarray:
        return {"x": self.x, "y": self.y, "z": self.z}[dim]

    def is_spectral(self, dim: str) -> bool:
        c = self.coord(dim)
        return dim in self.periodic and np.allclose(np.diff(c), c[1] - c[0], rtol=1e-9, atol=0)

    def period(self, dim: str) -> float:
        c = self.coord(dim)
        return float(c.size * (c[1] - c[0]))

    def wavenumbers(self, dim: str) -> np.ndarray:
        c = self.coord(dim)
        return 2 * np.pi * np.fft.fftfreq(c.size, d=c[1] - c[0])

    def diff(self, f: np.ndarray, dim: str, order: int = 1) -> np.ndarray:
        """d^order f / d dim^order along the axis ``dim`` of the trailing (z, y, x) axes."""
        ax = AXIS[dim]
        if self.is_spectral(dim):
            k = self.wavenumbers(dim)
            shape = [1] * f.ndim
            shape[ax] = k.size
            mult = (1j * k.reshape(shape)) ** order
            n = f.shape[ax]
            if n % 2 == 0 and order % 2 == 1:
                # the Nyquist mode has no well-defined odd derivative of a real field
                mult = mult.copy()
                idx = [slice(None)] * f.ndim
                idx[ax] = n // 2
                mult[tuple(idx)] = 0
            return np.real(np.fft.ifft(np.fft.fft(f, axis=ax) * mult, axis=ax))
        out = f
        for _ in range(order):
            out = np.gradient(out, self.coord(dim), axis=ax, edge_order=2)
        return out

    def gradient(self, f: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(df/dx, df/dy, df/dz)."""
        return self.diff(f, "x"), self.diff(f, "y"), self.diff(f, "z")

    def integrate(self, f: np.ndarray) -> np.ndarray:
        """Integral over the domain of the trailing (z, y, x) axes (quadrature)."""
        return np.tensordot(f, self.cell_volume, axes=([-3, -2, -1], [0, 1, 2]))

    def clamp(self, points: np.ndarray) -> np.ndarray:
        """Positions (..., 3) as (x, y, z) clipped into the grid's bounding box."""
        lo = np.array([self.x[0], self.y[0], self.z[0]])
        hi = np.array([self.x[-1], self.y[-1], self.z[-1]])
        return np.clip(points, lo, hi)

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Whether positions (..., 3) lie inside the grid's bounding box."""
        lo = np.array([self.x[0], self.y[0], self.z[0]])
        hi = np.array([self.x[-1], self.y[-1], self.z[-1]])
        p = np.asarray(points)
        return np.all((p >= lo) & (p <= hi), axis=-1)
