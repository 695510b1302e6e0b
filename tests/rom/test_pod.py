"""POD by the method of snapshots: checked against an SVD of the weighted data and known spectra."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from helpers.pod_case import WEIGHTS, nonuniform_grid, quadrature, random_snapshots
from romexp.data.grid import Grid
from romexp.rom.pod import dataset_component_weights, fit_pod, pod_from_dataset

COMPS = ("u", "v", "w")


def svd_pod(X: np.ndarray, grid: Grid, weights=WEIGHTS):
    """Reference POD: SVD of the mean-removed, sqrt(weight)-scaled data matrix / sqrt(m)."""
    m = X.shape[0]
    Xf = (X - X.mean(axis=0)).reshape(m, -1)
    sq = np.sqrt(quadrature(grid, weights))
    _, s, vt = np.linalg.svd(Xf * sq / np.sqrt(m), full_matrices=False)
    return s**2, vt / sq  # energies, modes (rows)


def known_spectrum_snapshots(grid: Grid, lam: np.ndarray, m=30, seed=1):
    """Snapshots ubar + sum_l sqrt(m lam_l) T_kl psi_l with psi weighted-orthonormal, T orthonormal zero-mean."""
    rng = np.random.default_rng(seed)
    p = lam.size
    n = 3 * int(np.prod(grid.shape))
    q = quadrature(grid)
    psi, _ = np.linalg.qr(rng.standard_normal((n, p)) * np.sqrt(q)[:, None])
    psi = psi / np.sqrt(q)[:, None]  # (n, p), sum q psi_i psi_j = delta
    T = rng.standard_normal((m, p))
    T -= T.mean(axis=0)
    T, _ = np.linalg.qr(T)  # orthonormal columns, still zero-mean
    X = (T * np.sqrt(m * lam)) @ psi.T + rng.standard_normal(n)
    return X.reshape((m, 3) + grid.shape)


def test_pod_matches_svd_energies_and_modes():
    g = nonuniform_grid()
    X = random_snapshots(g)
    basis = fit_pod(X, g, COMPS, WEIGHTS, n_modes=10)
    lam_ref, modes_ref = svd_pod(X, g)
    np.testing.assert_allclose(basis.energies, lam_ref[:10], rtol=1e-9)
    np.testing.assert_allclose(basis.spectrum[:20], lam_ref[:20], rtol=1e-6, atol=1e-12 * lam_ref[0])
    np.testing.assert_allclose(basis.mean, X.mean(axis=0), rtol=0, atol=1e-12)
    mine = basis.modes.reshape(10, -1)
    for l in range(10):
        sign = np.sign(mine[l] @ modes_ref[l])
        np.testing.assert_allclose(mine[l], sign * modes_ref[l], atol=1e-7 * np.abs(modes_ref[l]).max())


def test_pod_modes_orthonormal_and_coefficients_carry_energies():
    g = nonuniform_grid()
    X = random_snapshots(g, seed=3)
    basis = fit_pod(X, g, COMPS, WEIGHTS, n_modes=12)
    G = basis.inner(basis.modes, basis.modes)
    np.testing.assert_allclose(G, np.eye(12), atol=1e-12)
    a = basis.project(X)
    np.testing.assert_allclose(a.mean(axis=0), 0.0, atol=1e-9 * np.sqrt(basis.energies[0]))
    cov = a.T @ a / X.shape[0]
    np.testing.assert_allclose(np.diag(cov), basis.energies, rtol=1e-8)
    np.testing.assert_allclose(cov - np.diag(np.diag(cov)), 0.0, atol=1e-9 * basis.energies[0])
    assert np.all(np.diff(basis.energies) <= 0)


@pytest.mark.parametrize("r", [1, 3, 7, 15])
def test_reconstruction_error_is_sum_of_discarded_energies(r):
    g = nonuniform_grid()
    X = random_snapshots(g, seed=5, rank=20, noise=0.05)
    basis = fit_pod(X, g, COMPS, WEIGHTS, n_modes=r)
    resid = X - basis.reconstruct(basis.project(X))
    q = basis.quadrature
    mse = float(np.mean(np.sum(resid**2 * q, axis=(1, 2, 3, 4))))
    np.testing.assert_allclose(mse, basis.spectrum[r:].sum(), rtol=1e-8)


def test_known_spectrum_and_energy_truncation():
    g = nonuniform_grid()
    lam = np.array([50.0, 20.0, 12.0, 8.0, 5.0, 3.0, 2.0])  # total 100
    X = known_spectrum_snapshots(g, lam)
    full = fit_pod(X, g, COMPS, WEIGHTS)
    assert full.n_modes == lam.size  # rank detection: zero-energy modes dropped
    np.testing.assert_allclose(full.energies, lam, rtol=1e-10)
    np.testing.assert_allclose(full.spectrum[lam.size :], 0.0, atol=0)
    for frac, expect in [
        (0.5, 1),
        (0.5000001, 2),
        (0.7, 2),
        (0.82, 3),
        (0.9, 4),
        (0.95, 5),
        (0.98, 6),
        (0.99, 7),
        (1.0, 7),
    ]:
        assert fit_pod(X, g, COMPS, WEIGHTS, energy=frac).n_modes == expect, frac
    # both given: the energy count capped at n_modes
    assert fit_pod(X, g, COMPS, WEIGHTS, n_modes=3, energy=0.95).n_modes == 3
    assert fit_pod(X, g, COMPS, WEIGHTS, n_modes=6, energy=0.7).n_modes == 2


def test_argument_validation_names_parameter_and_range():
    g = nonuniform_grid()
    X = random_snapshots(g, m=8, rank=20)
    with pytest.raises(ValueError, match=r"n_modes=8.*1\.\.7"):
        fit_pod(X, g, COMPS, WEIGHTS, n_modes=8)
    for bad in (0, -2, 2.5, True):
        with pytest.raises(ValueError, match="n_modes"):
            fit_pod(X, g, COMPS, WEIGHTS, n_modes=bad)
    for bad in (0.0, -0.1, 1.5, float("nan")):
        with pytest.raises(ValueError, match=r"energy.*\(0, 1\]|energy=nan"):
            fit_pod(X, g, COMPS, WEIGHTS, energy=bad)
    with pytest.raises(ValueError, match="component_weights"):
        fit_pod(X, g, COMPS, [1.0, 1.0])
    with pytest.raises(ValueError, match="component_weights"):
        fit_pod(X, g, COMPS, [1.0, 0.0, 1.0])
    with pytest.raises(ValueError, match="components"):
        fit_pod(X, g, ("u", "v"), [1.0, 1.0])
    with pytest.raises(ValueError, match="grid"):
        fit_pod(X[:, :, :-1], g, COMPS, WEIGHTS)
    with pytest.raises(ValueError, match="at least 2"):
        fit_pod(X[:1], g, COMPS, WEIGHTS)
    # rank-deficient data: asking for more modes than carry energy fails clearly
    lam = np.array([3.0, 1.0])
    Xk = known_spectrum_snapshots(g, lam, m=10)
    with pytest.raises(ValueError, match=r"n_modes=4.*rank.*1\.\.2"):
        fit_pod(Xk, g, COMPS, WEIGHTS, n_modes=4)


def _dataset(X: np.ndarray, g: Grid, comps=COMPS, weights=None) -> xr.Dataset:
    t = np.arange(X.shape[0]) * 600.0
    data = {c: (("time", "z", "y", "x"), X[:, i]) for i, c in enumerate(comps)}
    attrs = {"periodic": " ".join(sorted(g.periodic))}
    if weights is not None:
        attrs["inner_product_weights"] = weights
    return xr.Dataset(data, coords={"time": t, "z": g.z, "y": g.y, "x": g.x}, attrs=attrs)


def test_pod_from_dataset_uses_grid_and_weights():
    g = nonuniform_grid()
    X = random_snapshots(g, seed=7)
    ds = _dataset(X, g, weights=list(WEIGHTS))
    b = pod_from_dataset(ds, n_modes=5)
    ref = fit_pod(X, g, COMPS, WEIGHTS, n_modes=5)
    np.testing.assert_allclose(b.energies, ref.energies, rtol=1e-12)
    np.testing.assert_allclose(np.abs(b.inner(b.modes, ref.modes)), np.eye(5), atol=1e-9)
    assert b.grid.periodic == frozenset({"x", "y"}) and b.components == COMPS
    # weights default to ones
    b1 = pod_from_dataset(_dataset(X, g), n_modes=5)
    np.testing.assert_allclose(b1.component_weights, 1.0)
    np.testing.assert_allclose(b1.energies, fit_pod(X, g, COMPS, None, n_modes=5).energies, rtol=1e-12)
    # energy truncation is passed through
    assert pod_from_dataset(ds, energy=1.0).n_modes == ref.spectrum.astype(bool).sum()


def test_dataset_weights_without_w():
    g = nonuniform_grid()
    X = random_snapshots(g, seed=8)[:, :2]
    ds = _dataset(X, g, comps=("u", "v"), weights=[2.0, 3.0, 9.0])
    np.testing.assert_allclose(dataset_component_weights(ds), [2.0, 3.0])
    b = pod_from_dataset(ds, n_modes=3)
    assert b.components == ("u", "v") and b.modes.shape == (3, 2) + g.shape
    ds.attrs["inner_product_weights"] = "2 3"
    np.testing.assert_allclose(dataset_component_weights(ds), [2.0, 3.0])
    ds.attrs["inner_product_weights"] = [1.0, 2.0, 3.0, 4.0]
    with pytest.raises(ValueError, match="inner_product_weights"):
        pod_from_dataset(ds)
