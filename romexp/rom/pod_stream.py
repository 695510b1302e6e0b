"""POD of data larger than memory: the method of snapshots with a Gram matrix built block by block.

``fit_pod`` (romexp.rom.pod) holds the whole (m, N) snapshot matrix. Here the snapshots stay in
a lazily opened dataset (xarray over netCDF files, with or without dask; ``open_era5_lazy`` for
ERA5's layout) and are read in spatial blocks of all m snapshots:

- pass 1, per block b of grid points: the temporal mean of the block, the centred, weighted
  block Xw_b (m, n_b), and U += Xw_b Xw_b^T / m. The correlation matrix U of (eig) is the sum of
  the blocks' contributions because the inner product is a sum over points;
- U's eigenpairs and the truncation exactly as ``fit_pod`` (``eig_truncate``);
- pass 2, per block: the modes there, Phi_b = (C_r / sqrt(m lambda_r))^T (X_b - mean_b), then one
  Cholesky re-orthonormalization of the assembled modes, as ``fit_pod`` does.

The result is the same ``ModalBasis`` as ``fit_pod`` of the loaded array, up to round-off (the
Gram sums are added in another order) and the sign of each mode (an eigenvector's sign is
arbitrary; modes of equal energies would only be determined up to a rotation among them).

Memory: the m x m Gram matrix and its eigenvectors (2 * 8 m^2 bytes, plus eigh's workspace of
about the same), the result (mean and r modes: 8 (r + 1) n_comp N bytes), and one block (the read
block, its weighted copy: 2 * 8 m n_b bytes). ``max_memory_mb`` caps the sum: the block size is
what is left, and a cap too small for the Gram matrix and the result is refused with the numbers.
The data read is then independent of the memory cap, and the peak memory grows with m^2 and the
result's size, not with the data's size m N. Blocks are whole (z, y) rows of x, so every read is
a hyperslab of the files (netCDF4 reads only that).

``project_streamed(basis, ds, max_memory_mb)`` gives the coefficients a(t_k) = <u_k - ubar, phi_l>
of a dataset block by block in the same way (an (m, r) result).
"""

from __future__ import annotations

import glob
import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import scipy.linalg
import xarray as xr

from romexp.data.contract import velocity_components
from romexp.data.grid import Grid
from romexp.rom.basis import ModalBasis
from romexp.rom.pod import _check_truncation, check_weights, dataset_component_weights, eig_truncate

MB = 1 << 20
EIGH_FACTOR = 4
"""U, its eigenvectors and eigh's workspace: about 4 m x m float64 arrays at the peak."""
BLOCK_FACTOR = 3
"""A block as read (float64 or cast to it), its centred/weighted copy, and a product's temporary."""


class MemoryCapError(ValueError):
    """``max_memory_mb`` is too small for the Gram matrix and the result of this data set."""


def _grid_lazy(ds: xr.Dataset) -> Grid:
    return Grid.from_dataset(ds)  # coordinates and cell_volume (z, y, x): small, read eagerly


def plan_blocks(
    m: int, nc: int, shape: tuple[int, int, int], r_max: int, max_memory_mb: float
) -> tuple[list[tuple[slice, slice]], dict]:
    """Blocks (levels z0:z1, rows y0:y1) that fit the cap, and the budget they were planned with
    (bytes): several whole levels when they fit, else rows of one level."""
    nz, ny, nx = shape
    n_points = nz * ny * nx
    cap = float(max_memory_mb) * MB
    gram = EIGH_FACTOR * 8.0 * m * m
    result = 8.0 * (r_max + 1) * nc * n_points + 8.0 * n_points  # mean + modes + the weights q
    per_row = BLOCK_FACTOR * 8.0 * m * nc * nx
    avail = cap - gram - result
    budget = {"cap": cap, "gram": gram, "result": result, "per_row": per_row, "avail": avail}
    if avail < per_row:
        raise MemoryCapError(
            f"max_memory_mb={max_memory_mb:g} is too small for this data set: the Gram matrix of m={m} snapshots "
            f"needs {gram / MB:.1f} MB, the result (mean + up to {r_max} modes of {nc} x {n_points} points) "
            f"{result / MB:.1f} MB and one block (one row of {nx} points x {m} snapshots) {per_row / MB:.1f} MB; "
            f"give at least {(gram + result + per_row) / MB:.0f} MB, or fewer snapshots"
        )
    rows = max(1, int(avail // per_row))
    if rows >= ny:  # whole levels, as many as fit: fewer, larger reads
        kz = rows // ny
        blocks = [(slice(k, min(k + kz, nz)), slice(0, ny)) for k in range(0, nz, kz)]
    else:
        blocks = [(slice(k, k + 1), slice(y0, min(y0 + rows, ny))) for k in range(nz) for y0 in range(0, ny, rows)]
    return blocks, budget


def _read_block(ds: xr.Dataset, comps: tuple[str, ...], zs: slice, ys: slice) -> np.ndarray:
    """(m, nc, nz_b, ny_b, nx) float64 of levels zs, rows ys, every snapshot (one hyperslab per component)."""
    out = None
    for i, c in enumerate(comps):
        a = ds[c].transpose("time", "z", "y", "x").isel(z=zs, y=ys).values
        if out is None:
            out = np.empty((a.shape[0], len(comps)) + a.shape[1:])
        out[:, i] = a
        del a
        if not np.all(np.isfinite(out[:, i])):
            raise ValueError(
                f"{c} has NaN or infinite values in levels {zs.start}-{zs.stop - 1}, rows {ys.start}-{ys.stop - 1}"
            )
    assert out is not None
    return out


def _blocks(ds, comps, blocks) -> Iterator[tuple[slice, slice, np.ndarray]]:
    for zs, ys in blocks:
        yield zs, ys, _read_block(ds, comps, zs, ys)


def fit_pod_streamed(
    ds: xr.Dataset,
    n_modes: int | None = None,
    energy: float | None = None,
    max_memory_mb: float = 1024.0,
    components: tuple[str, ...] | None = None,
    component_weights=None,
) -> ModalBasis:
    """POD basis of the velocity of a (lazily opened) contract dataset within ``max_memory_mb``
    (module docstring); the truncation as ``fit_pod``. Weights default to the dataset's
    ``inner_product_weights`` attribute (``dataset_component_weights``)."""
    comps = tuple(components or velocity_components(ds))
    nc = len(comps)
    m = int(ds.sizes["time"])
    if m < 2:
        raise ValueError(f"the dataset has m={m} snapshot(s); at least 2 are needed (the mean is removed)")
    _check_truncation(n_modes, energy)
    if n_modes is not None and n_modes > m - 1:
        raise ValueError(f"n_modes={n_modes} exceeds the number of snapshots - 1 (allowed 1..{m - 1}, m={m})")
    cw = check_weights(
        dataset_component_weights(ds, comps) if component_weights is None else component_weights, nc, comps
    )
    grid = _grid_lazy(ds)
    nz, ny, nx = grid.shape
    r_max = min(m - 1, n_modes) if n_modes is not None and energy is None else m - 1
    blocks, _ = plan_blocks(m, nc, grid.shape, r_max, max_memory_mb)
    w = grid.cell_volume / grid.volume  # (z, y, x)

    # pass 1: the mean and the Gram matrix, block by block
    mean = np.empty((nc, nz, ny, nx))
    U = np.zeros((m, m))
    for zs, ys, X in _blocks(ds, comps, blocks):
        mb = X.mean(axis=0)
        mean[:, zs, ys] = mb
        X -= mb
        X *= np.sqrt(cw[:, None, None, None] * w[zs, ys][None])[None]
        Xw = X.reshape(m, -1)
        U += Xw @ Xw.T
        del X, Xw
    U /= m
    lam, C, spectrum, _rank, r = eig_truncate(U, n_modes, energy)
    del U
    if r > r_max:  # only when energy picks more modes than planned (r_max = m - 1 then: never)
        raise MemoryCapError(f"{r} modes exceed the {r_max} the memory plan allowed")

    # pass 2: the modes, block by block
    A = (C[:, :r] / np.sqrt(m * lam[:r])).T  # (r, m)
    del C
    Phi = np.empty((r, nc, nz, ny, nx))
    for zs, ys, X in _blocks(ds, comps, blocks):
        X -= mean[:, zs, ys]
        Phi[:, :, zs, ys] = (A @ X.reshape(m, -1)).reshape((r,) + X.shape[1:])
        del X
    q = (cw[:, None, None, None] * w[None]).reshape(-1)
    P = Phi.reshape(r, -1)
    G = (P * q) @ P.T
    Lc = np.linalg.cholesky(0.5 * (G + G.T))
    P[:] = scipy.linalg.solve_triangular(Lc, P, lower=True)
    return ModalBasis(
        grid=grid,
        components=comps,
        component_weights=cw,
        mean=mean,
        modes=Phi,
        energies=lam[:r].copy(),
        spectrum=spectrum,
    )


def project_streamed(basis: ModalBasis, ds: xr.Dataset, max_memory_mb: float = 1024.0) -> np.ndarray:
    """(m, r) coefficients <u_k - ubar, phi_l> of the snapshots of ``ds`` on ``basis``, read block by block."""
    comps = basis.components
    m = int(ds.sizes["time"])
    r = basis.n_modes
    blocks, _ = plan_blocks(m, len(comps), basis.grid.shape, 0, max_memory_mb - 8.0 * m * r / MB)
    w = basis.grid.cell_volume / basis.grid.volume
    cw = np.asarray(basis.component_weights, float)
    out = np.zeros((m, r))
    for zs, ys, X in _blocks(ds, comps, blocks):
        X -= basis.mean[:, zs, ys]
        X *= (cw[:, None, None, None] * w[zs, ys][None])[None]
        out += X.reshape(m, -1) @ basis.modes[:, :, zs, ys].reshape(r, -1).T
    return out


def open_era5_lazy(paths, chunks: dict | str | None = None) -> xr.Dataset:
    """ERA5 pressure-level files (CDS layout: ``valid_time``/``time``, ``pressure_level``/``level``,
    ``latitude``, ``longitude``; ``u``, ``v`` in m/s) as a lazily read contract dataset for
    ``fit_pod_streamed``: dims (time, z, y, x), time in s since the first, z the standard-atmosphere
    altitude of the levels (ascending), y/x the local equirectangular projection about the box's
    centre (``romexp.data.era5_geometry``), ``cell_volume`` the spherical cells. ``paths``: a glob,
    a path or a list. With ``chunks=None`` nothing is read but the coordinates and every block is a
    netCDF hyperslab; ``chunks`` (dask) opens the files with dask (``{'time': -1, 'pressure_level': 1}``
    keeps a block's read to its level). No unit or quality checks: ``romexp.data.era5`` does those
    for data that fit in memory."""
    from romexp.data.era5_geometry import cell_volumes, project, standard_atmosphere_altitude

    if isinstance(paths, (str, Path)):
        files = sorted(glob.glob(str(paths))) or [str(paths)]
    else:
        files = [str(p) for p in paths]
    if len(files) == 1 and chunks is None:
        raw = xr.open_dataset(files[0])
    else:
        raw = xr.open_mfdataset(files, combine="by_coords", chunks=chunks or {}, parallel=False)
    ren = {}
    for canon, names in (
        ("time", ("valid_time", "time")),
        ("z", ("pressure_level", "level")),
        ("y", ("latitude",)),
        ("x", ("longitude",)),
    ):
        name = next((n for n in names if n in raw.dims), None)
        if name is None:
            raise ValueError(f"open_era5_lazy: no {names[0]} dimension in {files[0]} (dims {dict(raw.sizes)})")
        ren[name] = canon
    ds = raw[[v for v in ("u", "v") if v in raw.data_vars]].rename(ren)
    p = np.asarray(ds["z"].values, float) * 100.0  # hPa -> Pa
    alt = standard_atmosphere_altitude(p)
    lat, lon = np.asarray(ds["y"].values, float), np.asarray(ds["x"].values, float)
    ds = ds.isel(z=np.argsort(alt), y=np.argsort(lat), x=np.argsort(lon))  # ascending axes (still lazy)
    alt, lat, lon = np.sort(alt), np.sort(lat), np.sort(lon)
    lat0, lon0 = float((lat[0] + lat[-1]) / 2), float((lon[0] + lon[-1]) / 2)
    x, _ = project(lat0, lon, lat0, lon0)
    _, y = project(lat, lon0, lat0, lon0)
    t = ds["time"].values
    ts = (t - t[0]) / np.timedelta64(1, "s") if np.issubdtype(t.dtype, np.datetime64) else np.asarray(t, float)
    ds = ds.assign_coords(time=("time", ts, {"units": "s"}), z=("z", alt), y=("y", y), x=("x", x))
    ds["cell_volume"] = (("z", "y", "x"), cell_volumes(lat, lon, alt))
    ds.attrs = {"source": "era5 (lazy)", "lat0": lat0, "lon0": lon0}
    return ds


def snapshot_bytes(ds: xr.Dataset) -> int:
    """Bytes of the velocity snapshots of ``ds`` as float64 (what ``fit_pod`` would hold)."""
    comps = velocity_components(ds)
    return 8 * len(comps) * math.prod(int(ds.sizes[d]) for d in ("time", "z", "y", "x"))
