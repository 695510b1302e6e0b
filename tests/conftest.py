"""Shared builders for the tests: small grids, hand-made bases and models."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from romexp.data.grid import Grid
from romexp.rom.basis import ModalBasis
from romexp.rom.quadratic import QuadraticROM

# The strato set of this machine's checkouts (../shared/data/strato beside the repository) for the
# tests that read it, unless $ROMEXP_STRATO_DIR names another; romexp itself looks only at data.dir,
# $ROMEXP_STRATO_DIR and the user data directory (docs/paths.md).
_SHARED_STRATO = Path(__file__).resolve().parents[2] / "shared" / "data" / "strato"
if not os.environ.get("ROMEXP_STRATO_DIR") and _SHARED_STRATO.is_dir():
    os.environ["ROMEXP_STRATO_DIR"] = str(_SHARED_STRATO)


def small_grid(nx=9, ny=9, nz=7, half_km=500.0, zlo_km=15.0, zhi_km=30.0) -> Grid:
    return Grid(
        x=np.linspace(-half_km, half_km, nx) * 1e3,
        y=np.linspace(-half_km, half_km, ny) * 1e3,
        z=np.linspace(zlo_km, zhi_km, nz) * 1e3,
    )


def smooth_orthonormal_basis(
    grid: Grid, r: int, seed: int = 0, components=("u", "v"), mean_speed: float = 10.0
) -> ModalBasis:
    """Smooth random modes (low Fourier content), orthonormal in the basis inner product."""
    rng = np.random.default_rng(seed)
    nz, ny, nx = grid.shape
    Z, Y, X = np.meshgrid(np.linspace(0, 1, nz), np.linspace(0, 1, ny), np.linspace(0, 1, nx), indexing="ij")
    nc = len(components)
    raw = np.zeros((r, nc, nz, ny, nx))
    for i in range(r):
        for c in range(nc):
            for _ in range(3):
                kx, ky, kz = rng.integers(0, 3, size=3)
                ph = rng.uniform(0, 2 * np.pi, size=3)
                raw[i, c] += (
                    rng.normal()
                    * np.cos(np.pi * kx * X + ph[0])
                    * np.cos(np.pi * ky * Y + ph[1])
                    * np.cos(np.pi * kz * Z + ph[2])
                )
    weights = np.ones(nc)
    quad = weights[:, None, None, None] * (grid.cell_volume / grid.volume)[None]
    sq = np.sqrt(quad).reshape(-1)
    q, _ = np.linalg.qr((raw.reshape(r, -1) * sq).T)
    modes = (q.T / sq).reshape(raw.shape)
    mean = np.zeros((nc, nz, ny, nx))
    mean[0] = mean_speed * np.cos(2 * np.pi * Z)
    mean[1] = mean_speed * np.sin(2 * np.pi * Z)
    energies = np.sort(rng.uniform(1.0, 10.0, r))[::-1]
    return ModalBasis(
        grid=grid,
        components=tuple(components),
        component_weights=weights,
        mean=mean,
        modes=modes,
        energies=energies,
        spectrum=np.concatenate([energies, [0.1, 0.05]]),
    )


class KnownROM(QuadraticROM):
    """A flow model with given operators (for estimator and loop tests)."""

    def __init__(self, basis: ModalBasis, b, L, Q, max_substep_s: float = 600.0):
        self.basis_ = basis
        self.b_, self.L_, self.Q_ = np.asarray(b, float), np.asarray(L, float), np.asarray(Q, float)
        self.max_substep_s = max_substep_s
        self._set_bound(np.ones((1, self.b_.size)) * 100.0)

    def fit(self, train):
        return self


def rotating_rom(basis: ModalBasis, period_h: float = 12.0, quad: float = 1e-7) -> KnownROM:
    """Stable, weakly nonlinear dynamics: pairwise rotations, light damping, small quadratic."""
    r = basis.n_modes
    rng = np.random.default_rng(1)
    L = -np.eye(r) / (48 * 3600.0)
    om = 2 * np.pi / (period_h * 3600.0)
    for i in range(0, r - 1, 2):
        L[i, i + 1], L[i + 1, i] = om, -om
    Q = quad * rng.standard_normal((r, r, r))
    return KnownROM(basis, np.zeros(r), L, Q)


@pytest.fixture
def grid():
    return small_grid()


@pytest.fixture
def basis(grid):
    return smooth_orthonormal_basis(grid, r=6)


def dataset_from_basis(basis: ModalBasis, coeffs: np.ndarray, dt_s: float = 3600.0):
    """A contract dataset whose every snapshot is exactly ubar + Phi a_k (truth known)."""
    import xarray as xr

    fields = basis.reconstruct(coeffs)  # (T, nc, z, y, x)
    g = basis.grid
    t = np.arange(coeffs.shape[0]) * dt_s
    data = {c: (("time", "z", "y", "x"), fields[:, i], {"units": "m s-1"}) for i, c in enumerate(basis.components)}
    return xr.Dataset(
        data,
        coords={
            "time": ("time", t, {"units": "s"}),
            "z": ("z", g.z, {"units": "m"}),
            "y": ("y", g.y, {"units": "m"}),
            "x": ("x", g.x, {"units": "m"}),
        },
    )


class ScriptedPlanner:
    """A planner that returns a fixed input, optionally failing on chosen calls."""

    def __init__(self, horizon_h=1.0, u=0.0, fail_on=(), raise_on=()):
        self.horizon_h, self.u, self.fail_on, self.raise_on = horizon_h, u, set(fail_on), set(raise_on)
        self.calls = 0

    def setup(self, context):
        self.ctx = context

    def plan(self, x0, t, coeffs):
        from romexp.interfaces import PlanResult

        k = self.calls
        self.calls += 1
        if k in self.raise_on:
            raise RuntimeError("injected planner crash")
        N = self.ctx.n_steps
        u = np.full(N, self.u) + 0.01 * np.arange(N)
        if k in self.fail_on:
            return PlanResult(u=np.full(N, np.nan), x=np.zeros((N + 1, 3)), success=False, message="injected")
        return PlanResult(u=u, x=np.zeros((N + 1, 3)), success=True, solve_time_s=1e-3)
