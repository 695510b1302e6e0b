"""POD of data larger than memory: fit time and peak memory against data size (romexp.rom.pod_stream).

    .venv/bin/python benchmarks/pod_memory.py [--cap-mb 256] [--factors 0.5,1,2,4] [--snapshots 1000]

For each factor f it generates on disk (never in memory: written a few snapshots at a time with
netCDF4) a contract data set of u, v with ``--snapshots`` hourly snapshots whose float64 size is
f times the cap, then fits POD with ``fit_pod_streamed(max_memory_mb=cap)`` (flow_model.max_memory_mb)
in a fresh process, opened lazily with xarray. Printed per size: data size, grid, blocks, fit time,
the peak of NumPy's allocations (tracemalloc: the arrays the fit holds) and the process's peak RSS
growth over the same process after opening the data and a warm-up (first BLAS, LAPACK and netCDF
calls, which allocate their buffers once; ru_maxrss: what the OS sees, including the allocator),
both against the cap; and, for sizes that fit in memory, the largest mode difference from the
in-memory ``fit_pod`` (up to sign). Timings and memory are printed, never asserted.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

MB = 1 << 20
NZ = 16


def grid_for(bytes_target: float, m: int, nc: int = 2) -> tuple[int, int, int]:
    n = bytes_target / (8 * nc * m)
    side = max(3, round(math.sqrt(n / NZ)))
    return NZ, side, side


def generate(path: Path, m: int, shape: tuple[int, int, int], rank: int = 8, seed: int = 0) -> None:
    """A low-rank field plus noise, written ``chunk`` snapshots at a time (memory: a few snapshots)."""
    import netCDF4

    rng = np.random.default_rng(seed)
    nz, ny, nx = shape
    space = {c: rng.standard_normal((rank, nz, ny, nx)).astype(np.float32) for c in ("u", "v")}
    amp = 5.0 * 0.7 ** np.arange(rank)
    with netCDF4.Dataset(path, "w") as nc:
        for d, n in (("time", None), ("z", nz), ("y", ny), ("x", nx)):
            nc.createDimension(d, n)
        for d, vals in (("z", np.linspace(15e3, 20e3, nz)), ("y", np.arange(ny) * 25e3), ("x", np.arange(nx) * 25e3)):
            nc.createVariable(d, "f8", (d,))[:] = vals
        t = nc.createVariable("time", "f8", ("time",))
        var = {c: nc.createVariable(c, "f8", ("time", "z", "y", "x")) for c in ("u", "v")}
        chunk = max(1, int(16 * MB // (8 * nz * ny * nx)))
        for t0 in range(0, m, chunk):
            k = min(chunk, m - t0)
            a = rng.standard_normal((k, rank)) * amp
            t[t0 : t0 + k] = np.arange(t0, t0 + k) * 3600.0
            for c in ("u", "v"):
                f = np.tensordot(a, space[c], axes=(1, 0)) + 0.1 * rng.standard_normal((k, nz, ny, nx))
                var[c][t0 : t0 + k] = f + (10.0 if c == "u" else 0.0)


CHILD = r"""
import json, resource, sys, time, tracemalloc
import numpy as np, xarray as xr
from romexp.rom.pod_stream import fit_pod_streamed, plan_blocks
path, cap, n_modes, compare = sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), sys.argv[4] == "1"
ds = xr.open_dataset(path)
import scipy.linalg
# warm-up: BLAS/LAPACK thread buffers and the netCDF/HDF5 chunk cache are allocated on first use
_ = np.ones((256, 256)) @ np.ones((256, 256)); scipy.linalg.eigh(np.eye(256)); _ = ds["u"][:, 0, 0, 0].values
rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
blocks, _ = plan_blocks(ds.sizes["time"], 2, (ds.sizes["z"], ds.sizes["y"], ds.sizes["x"]), n_modes, cap)
tracemalloc.start()
t0 = time.perf_counter()
basis = fit_pod_streamed(ds, n_modes=n_modes, max_memory_mb=cap)
fit_s = time.perf_counter() - t0
peak = tracemalloc.get_traced_memory()[1]
tracemalloc.stop()
rss1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
out = {"fit_s": fit_s, "peak_mb": peak / 2**20, "rss_growth_mb": (rss1 - rss0) / 1024, "blocks": len(blocks)}
if compare:
    from romexp.data.contract import stack_velocity
    from romexp.data.grid import Grid
    from romexp.rom.pod import fit_pod
    t1 = time.perf_counter()
    ref = fit_pod(stack_velocity(ds), Grid.from_dataset(ds), ("u", "v"), n_modes=n_modes)
    out["in_memory_fit_s"] = time.perf_counter() - t1
    d = 0.0
    for i in range(n_modes):
        a, b = basis.modes[i].ravel(), ref.modes[i].ravel()
        d = max(d, float(np.max(np.abs(np.sign(a @ b) * a - b)) / np.max(np.abs(b))))
    out["max_mode_diff"] = d
print(json.dumps(out))
"""


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cap-mb", type=float, default=256.0, help="flow_model.max_memory_mb of the fits")
    ap.add_argument("--factors", default="0.5,1,2,4", help="data sizes as multiples of the cap")
    ap.add_argument("--snapshots", type=int, default=1000)
    ap.add_argument("--modes", type=int, default=10)
    ap.add_argument("--dir", default=None, help="where the generated files go (default: a temporary directory)")
    a = ap.parse_args(argv)
    factors = [float(f) for f in a.factors.split(",")]
    with tempfile.TemporaryDirectory(dir=a.dir) as tmp:
        print(f"POD within max_memory_mb={a.cap_mb:g} ({a.snapshots} snapshots, u and v, {a.modes} modes)")
        print(
            f"  {'data MB':>8} {'x cap':>5} {'grid z,y,x':>12} {'blocks':>6} {'gen s':>6} {'fit s':>7} "
            f"{'peak MB':>8} {'RSS+ MB':>8} {'in-mem fit s':>12} {'mode diff':>9}"
        )
        for f in factors:
            shape = grid_for(f * a.cap_mb * MB, a.snapshots)
            path = Path(tmp) / f"snap_{f:g}.nc"
            t0 = time.perf_counter()
            generate(path, a.snapshots, shape)
            gen_s = time.perf_counter() - t0
            data_mb = 8 * 2 * a.snapshots * math.prod(shape) / MB
            compare = f <= 1.0  # the in-memory POD only where the data fit under the cap
            r = subprocess.run(
                [sys.executable, "-c", CHILD, str(path), str(a.cap_mb), str(a.modes), "1" if compare else "0"],
                capture_output=True,
                text=True,
                env={**os.environ, "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS", "2")},
            )
            if r.returncode != 0:
                raise RuntimeError(r.stderr[-3000:])
            res = json.loads(r.stdout.strip().splitlines()[-1])
            inmem = f"{res['in_memory_fit_s']:12.1f}" if compare else f"{'-':>12}"
            diff = f"{res['max_mode_diff']:9.1e}" if compare else f"{'-':>9}"
            print(
                f"  {data_mb:8.0f} {data_mb / a.cap_mb:5.1f} {','.join(map(str, shape)):>12} {res['blocks']:6d} "
                f"{gen_s:6.1f} {res['fit_s']:7.1f} {res['peak_mb']:8.1f} {res['rss_growth_mb']:8.1f} {inmem} {diff}"
            )
            path.unlink()


if __name__ == "__main__":
    main()
