"""Proper orthogonal decomposition by the method of snapshots (paper eqs. PODopt, eig, modes).

Given m velocity snapshots u_k (m/s) on a grid, the temporal mean ubar is removed,
u'_k = u_k - ubar, and the correlation matrix

    U_ij = (1/m) <u'_i, u'_j>                                            (eig)

is formed with the inner product of ``romexp.rom.basis.ModalBasis`` (volume average,
per-component weights c_c). Its eigenpairs U c_l = lambda_l c_l, sorted by decreasing
lambda_l, give the modes

    phi_l = sum_k c_kl u'_k / sqrt(m lambda_l)                           (modes)

which are orthonormal, <phi_i, phi_j> = delta_ij, so dimensionless with unit mean square.
The projected coefficients a_l(t_k) = <u'_k, phi_l> (m/s) have mean square lambda_l over
the snapshots: lambda_l (m2 s-2) is the energy carried by mode l, and the mean-square
reconstruction error of the snapshots with r modes (the minimum of PODopt) is the sum of
the discarded lambda_l, l > r.

Removing the mean leaves at most m - 1 modes of non-zero energy; eigenvalues below a
relative round-off floor (``RANK_RTOL`` times the largest) count as zero: they carry no
energy and their modes would be round-off, so they are never returned.

The cost is one Gram product of the (m, N) snapshot matrix (N = n_comp * nz * ny * nx) and
one m x m symmetric eigen-decomposition; after the modes are formed they are
re-orthonormalized once (a Cholesky Gram–Schmidt sweep in the weighted inner product) so
that <phi_i, phi_j> = delta_ij holds to round-off even for weak modes.
"""

from __future__ import annotations

import numbers

import numpy as np
import scipy.linalg
import xarray as xr

from romexp.data.contract import stack_velocity, validate_dataset, velocity_components
from romexp.data.grid import Grid
from romexp.rom.basis import ModalBasis

RANK_RTOL = 1e-12
"""Eigenvalues of U below RANK_RTOL * max eigenvalue are treated as zero energy."""


def _check_truncation(n_modes, energy) -> None:
    if n_modes is not None:
        if isinstance(n_modes, bool) or not isinstance(n_modes, numbers.Integral):
            raise ValueError(f"n_modes={n_modes!r} must be a positive integer or None")
        if n_modes < 1:
            raise ValueError(f"n_modes={n_modes} must be >= 1 (or None for all modes)")
    if energy is not None:
        if isinstance(energy, bool) or not isinstance(energy, numbers.Real) or not np.isfinite(float(energy)):
            raise ValueError(f"energy={energy!r} must be a number in (0, 1] or None")
        if not 0.0 < float(energy) <= 1.0:
            raise ValueError(f"energy={energy} must lie in (0, 1] (cumulative energy fraction), or be None")


def n_modes_for_energy(spectrum: np.ndarray, energy: float) -> int:
    """Smallest r whose leading r eigenvalues hold at least ``energy`` of the total."""
    lam = np.clip(np.asarray(spectrum, dtype=float), 0.0, None)
    frac = np.cumsum(lam) / lam.sum()
    # tolerance so that energy=1.0 (or a fraction reached up to round-off) is attained
    return int(min(np.searchsorted(frac, float(energy) - 1e-12, side="left") + 1, lam.size))


def eig_truncate(U: np.ndarray, n_modes: int | None, energy: float | None):
    """Eigenpairs of the correlation matrix U (m, m), sorted by decreasing eigenvalue, and the
    truncation: (lam, C, spectrum, rank, r) with ``spectrum`` the eigenvalues with the zero-energy
    ones (below RANK_RTOL) set to 0, ``rank`` their count and ``r`` the modes kept."""
    m = U.shape[0]
    lam, C = scipy.linalg.eigh(U)
    order = np.argsort(lam)[::-1]
    lam, C = lam[order], C[:, order]
    lam_max = max(float(lam[0]), 0.0)
    rank = int(np.count_nonzero(lam > RANK_RTOL * lam_max)) if lam_max > 0 else 0
    spectrum = np.where(np.arange(m) < rank, lam, 0.0)
    if rank == 0:
        raise ValueError(
            "snapshots carry no fluctuation energy (all snapshots equal the mean); POD needs varying snapshots"
        )

    if energy is not None:
        r = n_modes_for_energy(spectrum[:rank], energy)
        if n_modes is not None:
            r = min(r, n_modes)
    elif n_modes is not None:
        r = int(n_modes)
        if r > rank:
            raise ValueError(
                f"n_modes={n_modes} exceeds the numerical rank of the snapshots: only "
                f"{rank} mode(s) carry non-zero energy (allowed range 1..{rank})"
            )
    else:
        r = rank
    return lam, C, spectrum, rank, r


def check_weights(component_weights, nc: int, components: tuple[str, ...]) -> np.ndarray:
    """The per-component weights as an (nc,) array (ones by default), checked finite and > 0."""
    cw = np.ones(nc) if component_weights is None else np.asarray(component_weights, dtype=float).reshape(-1)
    if cw.shape != (nc,):
        raise ValueError(f"component_weights={cw.tolist()} must have one weight per component ({nc}: {components})")
    if not np.all(np.isfinite(cw)) or np.any(cw <= 0):
        raise ValueError(f"component_weights={cw.tolist()} must be finite and > 0")
    return cw


def fit_pod(
    snapshots: np.ndarray,
    grid: Grid,
    components: tuple[str, ...],
    component_weights=None,
    n_modes: int | None = None,
    energy: float | None = None,
) -> ModalBasis:
    """POD basis of ``snapshots`` (m, n_comp, nz, ny, nx), m/s, by the method of snapshots.

    Truncation: ``n_modes`` keeps that many modes; ``energy`` in (0, 1] keeps the fewest
    modes whose cumulative energy fraction reaches it; when both are given the count is the
    energy count capped at ``n_modes``; when neither is, all modes of non-zero energy are
    kept. ``component_weights`` (n_comp,) defaults to ones (the paper's inner product).
    The returned basis holds the kept eigenvalues as ``energies`` and all non-negative
    eigenvalues (length m, zero-energy ones clipped to 0) as ``spectrum``.
    """
    X = np.asarray(snapshots, dtype=float)
    components = tuple(components)
    if X.ndim != 5:
        raise ValueError(f"snapshots has shape {X.shape}; expected (m, n_comp, nz, ny, nx)")
    m, nc = X.shape[:2]
    if m < 2:
        raise ValueError(f"snapshots has m={m} snapshot(s); at least 2 are needed (the mean is removed)")
    if len(components) != nc:
        raise ValueError(f"components={components} names {len(components)} component(s) but snapshots has n_comp={nc}")
    if tuple(X.shape[2:]) != tuple(grid.shape):
        raise ValueError(f"snapshots spatial shape {X.shape[2:]} does not match the grid {grid.shape} (z, y, x)")
    cw = check_weights(component_weights, nc, components)
    if not np.all(np.isfinite(X)):
        raise ValueError(f"snapshots has {int(np.count_nonzero(~np.isfinite(X)))} NaN or infinite values")
    _check_truncation(n_modes, energy)
    if n_modes is not None and n_modes > m - 1:
        raise ValueError(
            f"n_modes={n_modes} exceeds the number of snapshots - 1; allowed range "
            f"is 1..{m - 1} for m={m} snapshots (the mean is removed)"
        )

    mean = X.mean(axis=0)
    Xf = (X - mean).reshape(m, -1)
    q = (cw[:, None, None, None] * (grid.cell_volume / grid.volume)[None]).reshape(-1)
    sq = np.sqrt(q)
    Xw = Xf * sq  # <u_i, u_j> = Xw_i . Xw_j
    U = (Xw @ Xw.T) / m  # (eig)
    lam, C, spectrum, _rank, r = eig_truncate(U, n_modes, energy)

    # modes (eq. modes), normalized: <phi_l, phi_l> = c_l^T (m U) c_l = m lambda_l
    Phi = (C[:, :r] / np.sqrt(m * lam[:r])).T @ Xf  # (r, N)
    # one Cholesky Gram–Schmidt sweep in the weighted inner product (a no-op up to round-off
    # for strong modes; removes the amplified round-off of weak ones)
    G = (Phi * q) @ Phi.T
    Lc = np.linalg.cholesky(0.5 * (G + G.T))
    Phi = scipy.linalg.solve_triangular(Lc, Phi, lower=True)

    modes = Phi.reshape((r,) + X.shape[1:])
    return ModalBasis(
        grid=grid,
        components=components,
        component_weights=cw,
        mean=mean,
        modes=modes,
        energies=lam[:r].copy(),
        spectrum=spectrum,
    )


def dataset_component_weights(ds: xr.Dataset, components: tuple[str, ...] | None = None) -> np.ndarray:
    """Inner-product weights of the components of ``ds`` from ``attrs['inner_product_weights']``.

    Default all ones. The attribute holds one weight per velocity component present in the
    dataset, in the order u, v, w; a 3-weight (u, v, w) attribute on a dataset without w is
    also accepted (the weights of the present components are taken). A string of
    space- or comma-separated numbers is read too (netCDF round trips).
    """
    comps = tuple(components or velocity_components(ds))
    raw = ds.attrs.get("inner_product_weights")
    if raw is None:
        return np.ones(len(comps))
    if isinstance(raw, str):
        raw = [float(s) for s in raw.replace(",", " ").split()]
    w = np.atleast_1d(np.asarray(raw, dtype=float)).reshape(-1)
    if w.size == len(comps):
        return w
    if w.size == 3:
        return np.array([w[("u", "v", "w").index(c)] for c in comps])
    raise ValueError(
        f"inner_product_weights={w.tolist()} must hold one weight per velocity "
        f"component of the dataset ({len(comps)}: {comps}), in the order u, v, w"
    )


def pod_from_dataset(ds: xr.Dataset, n_modes: int | None = None, energy: float | None = None) -> ModalBasis:
    """POD basis of the velocity snapshots of a contract dataset (see ``fit_pod``)."""
    validate_dataset(ds, name="training dataset")
    comps = velocity_components(ds)
    X = stack_velocity(ds, comps)
    grid = Grid.from_dataset(ds)
    return fit_pod(X, grid, comps, dataset_component_weights(ds, comps), n_modes=n_modes, energy=energy)
