"""POD of data larger than memory (romexp.rom.pod_stream): the same modes as the in-memory POD,
the memory cap kept, the projections, and ERA5-layout files opened lazily."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from helpers.pod_case import WEIGHTS, nonuniform_grid, random_snapshots
from romexp.data.contract import stack_velocity
from romexp.data.grid import Grid
from romexp.rom.pod import fit_pod
from romexp.rom.pod_stream import (
    MemoryCapError,
    fit_pod_streamed,
    open_era5_lazy,
    plan_blocks,
    project_streamed,
    snapshot_bytes,
)


def contract_ds(X: np.ndarray, grid: Grid, comps=("u", "v", "w"), weights=WEIGHTS) -> xr.Dataset:
    m = X.shape[0]
    data = {c: (("time", "z", "y", "x"), X[:, i]) for i, c in enumerate(comps)}
    return xr.Dataset(
        data,
        coords={"time": np.arange(m) * 3600.0, "z": grid.z, "y": grid.y, "x": grid.x},
        attrs={"periodic": " ".join(sorted(grid.periodic)), "inner_product_weights": list(weights)},
    )


def assert_same_basis(a, b, tol=1e-8):
    """Same mean, energies and spectrum; modes equal up to the sign of each (to tol, relative to 1)."""
    np.testing.assert_allclose(a.mean, b.mean, rtol=0, atol=1e-12 * np.abs(b.mean).max())
    np.testing.assert_allclose(a.energies, b.energies, rtol=1e-10)
    np.testing.assert_allclose(a.spectrum, b.spectrum, rtol=1e-10, atol=1e-12 * b.spectrum[0])
    assert a.modes.shape == b.modes.shape
    for i in range(a.n_modes):
        pa, pb = a.modes[i].ravel(), b.modes[i].ravel()
        s = np.sign(pa @ pb)
        assert np.max(np.abs(s * pa - pb)) < tol * np.max(np.abs(pb)), f"mode {i}"


@pytest.mark.parametrize("lazy", ["netcdf", "dask"])
def test_same_modes_as_in_memory_pod(tmp_path, lazy):
    grid = nonuniform_grid()
    X = random_snapshots(grid, m=40, rank=12)
    path = tmp_path / "snap.nc"
    contract_ds(X, grid).to_netcdf(path)
    ref = fit_pod(X, grid, ("u", "v", "w"), WEIGHTS, n_modes=10)
    cap_mb = 0.15
    blocks, _ = plan_blocks(40, 3, grid.shape, 10, cap_mb)
    assert len(blocks) > grid.shape[0]  # rows of levels: the blocking is exercised
    with xr.open_dataset(path, chunks={"time": 7} if lazy == "dask" else None) as ds:
        if lazy == "dask":
            assert ds["u"].chunks is not None
        basis = fit_pod_streamed(ds, n_modes=10, max_memory_mb=cap_mb)
        assert_same_basis(basis, ref)
        # orthonormal in the weighted inner product
        G = np.array([[basis.inner(basis.modes[i], basis.modes[j]) for j in range(10)] for i in range(10)])
        np.testing.assert_allclose(G, np.eye(10), atol=1e-12)
        a = project_streamed(basis, ds, max_memory_mb=cap_mb)
        np.testing.assert_allclose(a, basis.project(X), rtol=1e-10, atol=1e-10 * np.abs(a).max())


def test_energy_truncation_matches(tmp_path):
    grid = nonuniform_grid()
    X = random_snapshots(grid, m=30, rank=8, seed=3)
    ref = fit_pod(X, grid, ("u", "v", "w"), WEIGHTS, energy=0.95)
    basis = fit_pod_streamed(contract_ds(X, grid), energy=0.95, max_memory_mb=1.0)
    assert basis.n_modes == ref.n_modes
    assert_same_basis(basis, ref)


def test_cap_too_small_is_refused_with_the_numbers():
    with pytest.raises(MemoryCapError, match=r"Gram matrix of m=2000 snapshots needs 122\.1 MB"):
        plan_blocks(2000, 2, (10, 20, 30), 10, 100.0)


def test_peak_memory_stays_under_a_cap_four_times_smaller_than_the_data(tmp_path):
    rng = np.random.default_rng(5)
    m, shape = 200, (10, 25, 40)
    grid = Grid(x=np.arange(shape[2]) * 1e3, y=np.arange(shape[1]) * 1e3, z=np.linspace(15e3, 20e3, shape[0]))
    path = tmp_path / "big.nc"
    coeff = rng.standard_normal((m, 6)) * (4.0 * 0.5 ** np.arange(6))
    ds0 = xr.Dataset(coords={"time": np.arange(m) * 3600.0, "z": grid.z, "y": grid.y, "x": grid.x})
    for c in ("u", "v"):
        space = rng.standard_normal((6, *shape))
        ds0[c] = (
            ("time", "z", "y", "x"),
            np.einsum("tk,kzyx->tzyx", coeff, space) + 0.01 * rng.standard_normal((m, *shape)),
        )
    ds0.to_netcdf(path)
    X = stack_velocity(ds0)
    del ds0
    cap_mb = 7.5
    with xr.open_dataset(path) as ds:
        assert snapshot_bytes(ds) >= 4 * cap_mb * (1 << 20)
        tracemalloc.start()
        basis = fit_pod_streamed(ds, n_modes=6, max_memory_mb=cap_mb)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
    assert peak <= cap_mb * (1 << 20), f"peak {peak / (1 << 20):.1f} MB > cap {cap_mb} MB"
    ref = fit_pod(X, grid, ("u", "v"), n_modes=6)
    assert_same_basis(basis, ref)


def era5_files(tmp_path, n_files=2, nt=12, seed=0):
    """ERA5 CDS-layout files: valid_time, pressure_level (hPa, descending), latitude (descending)."""
    rng = np.random.default_rng(seed)
    lev = np.array([100.0, 70.0, 50.0, 30.0])
    lat = np.array([45.0, 44.75, 44.5, 44.25, 44.0])
    lon = np.array([5.0, 5.25, 5.5, 5.75, 6.0, 6.25])
    paths = []
    for f in range(n_files):
        t = pd.date_range("2024-01-01", periods=nt, freq="h") + pd.Timedelta(hours=nt * f)
        shape = (nt, lev.size, lat.size, lon.size)
        ds = xr.Dataset(
            {"u": (("valid_time", "pressure_level", "latitude", "longitude"), 10 + rng.standard_normal(shape))},
            coords={"valid_time": t, "pressure_level": lev, "latitude": lat, "longitude": lon},
        )
        ds["v"] = (ds["u"].dims, rng.standard_normal(shape))
        p = tmp_path / f"era5_{f}.nc"
        ds.to_netcdf(p)
        paths.append(p)
    return paths


def test_era5_layout_opened_lazily_then_the_same_pod(tmp_path):
    era5_files(tmp_path)
    ds = open_era5_lazy(str(tmp_path / "era5_*.nc"), chunks={"valid_time": 6})
    assert ds["u"].chunks is not None  # dask-backed, not loaded
    assert dict(ds.sizes) == {"time": 24, "z": 4, "y": 5, "x": 6}
    assert np.all(np.diff(ds["z"].values) > 0) and np.all(np.diff(ds["y"].values) > 0)
    np.testing.assert_allclose(ds["time"].values, np.arange(24) * 3600.0)
    basis = fit_pod_streamed(ds, n_modes=5, max_memory_mb=0.5)
    loaded = ds.load()
    grid = Grid.from_dataset(loaded)
    ref = fit_pod(stack_velocity(loaded), grid, ("u", "v"), n_modes=5)
    assert_same_basis(basis, ref)
    # the first level of the lazy set is the highest pressure (lowest altitude), latitude ascending
    raw = xr.open_dataset(tmp_path / "era5_0.nc")
    np.testing.assert_array_equal(loaded["u"].values[0, 0, 0], raw["u"].sel(pressure_level=100.0, latitude=44.0)[0])


def test_pod_galerkin_with_a_memory_cap_predicts_the_same_fields(tmp_path, basis):
    """flow_model.max_memory_mb: the same model (up to mode signs) from the streamed fit of a lazily
    opened file: the same forecast fields."""
    from helpers.models import dataset_from_basis
    from romexp.rom.galerkin import PODGalerkin

    rng = np.random.default_rng(2)
    t = np.arange(60)
    coeffs = np.stack([np.sin(2 * np.pi * t / (9 + 3 * i) + i) * (6 - i) for i in range(6)], axis=1)
    train = dataset_from_basis(basis, coeffs + 0.05 * rng.standard_normal(coeffs.shape))
    train.to_netcdf(tmp_path / "train.nc")
    ref = PODGalerkin(n_modes=4, viscosity_m2ps=50.0).fit(train)
    with xr.open_dataset(tmp_path / "train.nc") as lazy:
        capped = PODGalerkin(n_modes=4, viscosity_m2ps=50.0, max_memory_mb=0.5).fit(lazy)
    assert_same_basis(capped.basis_, ref.basis_)
    field0 = stack_velocity(train)[10]
    fa = ref.basis_.reconstruct(ref.forecast(ref.basis_.project(field0), 600.0, 6))
    fb = capped.basis_.reconstruct(capped.forecast(capped.basis_.project(field0), 600.0, 6))
    np.testing.assert_allclose(fb, fa, rtol=0, atol=1e-8 * np.abs(fa).max())
    np.testing.assert_allclose(
        np.abs(capped.train_coeffs_), np.abs(ref.train_coeffs_), atol=1e-9 * np.abs(ref.train_coeffs_).max()
    )
    with pytest.raises(ValueError, match="max_memory_mb"):
        PODGalerkin(max_memory_mb=-1)
