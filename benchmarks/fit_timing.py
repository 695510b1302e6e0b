"""Fit-time figures (formerly wall-clock asserts in the tests): POD at the paper's ERA5 size and
the Galerkin operators at the default NS size. Prints seconds; asserts nothing (``make bench``).

    python benchmarks/fit_timing.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from romexp.data.grid import Grid
from romexp.rom.basis import ModalBasis
from romexp.rom.galerkin import galerkin_operators
from romexp.rom.pod import fit_pod


def pod_era5_size() -> float:
    """~900 hourly snapshots of 3 x 8 x 12 x 12, 20 modes (the paper's ERA5 size)."""
    g = Grid(x=np.arange(12) * 12e3, y=np.arange(12) * 18e3, z=np.linspace(15e3, 30e3, 8))
    rng = np.random.default_rng(0)
    X = (rng.standard_normal((900, 25)) @ rng.standard_normal((25, 3 * 8 * 12 * 12))).reshape(900, 3, 8, 12, 12)
    t0 = time.perf_counter()
    fit_pod(X, g, ("u", "v", "w"), None, n_modes=20)
    return time.perf_counter() - t0


def galerkin_default_size() -> float:
    """Operators b, L, Q of r = 20 random modes on a 32 x 32 x 16 periodic grid."""
    g = Grid(x=np.arange(32) * 1e3, y=np.arange(32) * 1e3, z=np.arange(16) * 500.0, periodic=frozenset("xyz"))
    rng = np.random.default_rng(0)
    r = 20
    basis = ModalBasis(
        grid=g,
        components=("u", "v", "w"),
        component_weights=np.ones(3),
        mean=rng.standard_normal((3,) + g.shape),
        modes=rng.standard_normal((r, 3) + g.shape),
        energies=np.ones(r),
    )
    t0 = time.perf_counter()
    galerkin_operators(basis, (1.0, 1.0, 0.1))
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    for name, fn in (
        ("fit_pod, 900 x 3x8x12x12, r=20", pod_era5_size),
        ("galerkin_operators, 32x32x16, r=20", galerkin_default_size),
    ):
        ts = sorted(fn() for _ in range(args.repeat))
        print(f"{name:40s} min {ts[0]:.3f} s  median {ts[len(ts) // 2]:.3f} s")


if __name__ == "__main__":
    main()
