"""Stationary statistics of a forecast error, and the Karhunen-Loeve modes they give.

Why. A forecast error over independent episodes is a few realisations of a random field; the
sample POD of so few realisations (strato: 9-10 episodes, each decorrelating over hours to a day)
fits their particular shapes: in-sample its leading modes carry 3-10x the variance they carry
on a new episode, so a Kalman filter with that P0 trusts them far too much (measured on strato,
leave-one-episode-out: mode-1 variance 0.18 m2 s-2 in training, 0.06 on the held-out episode).
Estimating the covariance under HORIZONTAL STATIONARITY pools every pair of points at the same
lag over all times and episodes, so it generalises. Model (separable):
    Cov[e_c(z, y, x), e_c'(z', y', x')] = Cv[(c, z), (c', z')] rho_y(|y - y'|) rho_x(|x - x'|)
Cv (m2 s-2) the full covariance of a column (components x levels, averaged over the horizontal
positions), rho_x, rho_y the horizontal correlations by lag (averaged over all pairs, components,
levels, times), on the uniform horizontal grid; their Toeplitz matrices are made positive
semi-definite by clipping negative eigenvalues (sampling noise at long lags).

Karhunen-Loeve modes: the eigenvectors of that covariance in the basis's inner product are the
Kronecker products v (x) y_j (x) x_k of the eigenvectors of Wv^1/2 Cv Wv^1/2 (Wv the column's
quadrature: component weight x level thickness), of R_y and of R_x, with eigenvalues
lambda_v mu_j nu_k (x, y weights taken uniform; the kept modes are re-orthonormalised once in
the exact quadrature). The leading ``n_modes`` of them are the error basis; ``spectrum`` holds
all eigenvalues (their sum is the mean-square error), so the discarded energy is the
representation error of the truncation.

Mean. The error's mean ebar is estimated from the per-segment (per-forecast) means m_s,
s = 1..S, shrunk toward 0 by the positive-part James-Stein factor
    ebar = max(0, 1 - (1/S) tr_W Var_s(m_s) / ||mean_s m_s||_W^2) mean_s m_s,
so a mean that the episodes do not agree on (sampling noise) is not added to the forecast
(strato: rms of the raw mean 0.19 m/s, pure noise; adding it raised the held-out RMSE from
1.00 to 1.04 m/s).

Correlation scales (``correlation_scales``) for the GP correction: the squared-exponential
length scales exp(-h^2 / (2 l^2)) fitted by least squares to the empirical correlations in x/y
(pooled), altitude (from Cv) and time (inside segments), over the lags before the correlation
first drops below 1/e^2 (the kernel's core), and the rms error.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.optimize
import xarray as xr

from romexp.data.contract import segments, stack_velocity, validate_dataset, velocity_components
from romexp.data.grid import Grid
from romexp.rom.basis import ModalBasis
from romexp.rom.pod import dataset_component_weights, n_modes_for_energy


@dataclass(frozen=True, eq=False)
class StationaryCovariance:
    """The separable model of the module docstring, with the empirical correlograms."""

    vertical: np.ndarray  # (nc * nz, nc * nz) m2 s-2: Cv of the stacked column (component-major)
    corr_x: np.ndarray  # (nx,) correlation at lags 0..nx-1 grid steps
    corr_y: np.ndarray  # (ny,)
    corr_t: np.ndarray  # (nt,) correlation at time lags 0..nt-1 sampling steps (inside segments)
    dx: float  # m, horizontal grid steps
    dy: float
    dt: float  # s, the sampling step (nan without a time pair)


def _psd_toeplitz(r: np.ndarray) -> np.ndarray:
    R = scipy.linalg.toeplitz(r)
    lam, V = np.linalg.eigh(R)
    return (V * np.clip(lam, 0.0, None)) @ V.T


def _uniform_step(c: np.ndarray, name: str) -> float:
    d = np.diff(np.asarray(c, float))
    if d.size == 0 or not np.allclose(d, d[0], rtol=1e-3):
        raise ValueError(
            f"stationary error modes need a uniform horizontal grid: {name} spacing varies "
            f"({d.min() if d.size else 0:g} to {d.max() if d.size else 0:g} m); use the POD modes"
        )
    return float(d[0])


def _lag_corr(E: np.ndarray, axis: int) -> np.ndarray:
    """Correlation by lag along ``axis`` of anomalies E, pooled over all other axes."""
    n = E.shape[axis]
    var = float(np.mean(E**2))
    out = np.empty(n)
    for h in range(n):
        a = np.take(E, np.arange(0, n - h), axis=axis)
        b = np.take(E, np.arange(h, n), axis=axis)
        out[h] = float(np.mean(a * b)) / var
    return out


def shrunk_mean(E: np.ndarray, segs: Sequence[slice], quadrature: np.ndarray) -> tuple[np.ndarray, float]:
    """(ebar (nc, nz, ny, nx), shrinkage factor in [0, 1]) of samples E (T, nc, nz, ny, nx)."""
    M = np.stack([E[s].mean(axis=0) for s in segs if s.stop > s.start])
    mbar = M.mean(axis=0)
    S = M.shape[0]
    if S < 2:
        return mbar, 1.0
    noise = float(np.sum(quadrature * M.var(axis=0, ddof=1))) / S
    size = float(np.sum(quadrature * mbar**2))
    f = max(0.0, 1.0 - noise / size) if size > 0 else 0.0
    return f * mbar, f


def estimate_covariance(A: np.ndarray, grid: Grid, segs: Sequence[slice], times: np.ndarray) -> StationaryCovariance:
    """The separable stationary model of anomalies A (T, nc, nz, ny, nx) (module docstring)."""
    A = np.asarray(A, float)
    T, nc, nz, ny, nx = A.shape
    dx, dy = _uniform_step(grid.x, "x"), _uniform_step(grid.y, "y")
    cols = np.moveaxis(A, (3, 4), (1, 2)).reshape(T * ny * nx, nc * nz)
    Cv = cols.T @ cols / cols.shape[0]
    corr_x, corr_y = _lag_corr(A, 4), _lag_corr(A, 3)
    t = np.asarray(times, float)
    pieces = [A[s] for s in segs if s.stop - s.start >= 2]
    if pieces:
        n_t = max(p.shape[0] for p in pieces)
        var = float(np.mean(A**2))
        corr_t = np.full(n_t, np.nan)
        for h in range(n_t):
            prods = [np.mean(p[: p.shape[0] - h] * p[h:]) * (p.shape[0] - h) for p in pieces if p.shape[0] > h]
            cnt = sum(p.shape[0] - h for p in pieces if p.shape[0] > h)
            corr_t[h] = float(np.sum(prods)) / cnt / var
        dt = float(np.median(np.concatenate([np.diff(t[s]) for s in segs if s.stop - s.start >= 2])))
    else:
        corr_t, dt = np.ones(1), float("nan")
    return StationaryCovariance(
        vertical=0.5 * (Cv + Cv.T), corr_x=corr_x, corr_y=corr_y, corr_t=corr_t, dx=dx, dy=dy, dt=dt
    )


def kl_basis(
    cov: StationaryCovariance,
    grid: Grid,
    components: tuple[str, ...],
    component_weights: np.ndarray,
    mean: np.ndarray,
    n_modes: int | None,
    energy: float | None = None,
) -> ModalBasis:
    """The leading Karhunen-Loeve modes of ``cov`` (module docstring) as an error basis: ``n_modes``
    of them, or the fewest holding ``energy`` of the variance (capped at ``n_modes`` if both)."""
    nc, (nz, ny, nx) = len(components), grid.shape
    q = np.asarray(component_weights, float)[:, None, None, None] * (grid.cell_volume / grid.volume)[None]
    wv = q.sum(axis=(2, 3)).reshape(-1)  # column weights (nc * nz,)
    sv = np.sqrt(wv)
    lv, Vv = np.linalg.eigh(sv[:, None] * cov.vertical * sv[None])
    Vv = Vv / sv[:, None]  # <v_i, v_j>_Wv = delta_ij
    ly, Vy = np.linalg.eigh(_psd_toeplitz(cov.corr_y) / ny)
    lx, Vx = np.linalg.eigh(_psd_toeplitz(cov.corr_x) / nx)
    lv, ly, lx = (np.clip(v, 0.0, None) for v in (lv, ly, lx))
    lam = (lv[:, None, None] * ly[None, :, None] * lx[None, None, :]).reshape(-1)
    order = np.argsort(lam)[::-1]
    rank = int(np.count_nonzero(lam > 1e-12 * lam[order[0]]))
    if energy is not None:
        k = n_modes_for_energy(lam[order[:rank]], energy)
        n_modes = k if n_modes is None else min(k, int(n_modes))
    n_modes = rank if n_modes is None else int(n_modes)
    if not 1 <= n_modes <= rank:
        raise ValueError(
            f"flow_model.n_modes={n_modes}: the stationary error covariance has {rank} modes "
            f"of non-zero energy; choose 1..{rank}"
        )
    iv, iy, ix = np.unravel_index(order[:n_modes], (lv.size, ly.size, lx.size))
    modes = np.einsum("mr,yr,xr->rmyx", Vv[:, iv], Vy[:, iy] * np.sqrt(ny), Vx[:, ix] * np.sqrt(nx))
    modes = modes.reshape(n_modes, nc, nz, ny, nx)
    flat = modes.reshape(n_modes, -1)
    G = (flat * q.reshape(-1)) @ flat.T  # exact quadrature: re-orthonormalise
    L = np.linalg.cholesky(0.5 * (G + G.T))
    modes = scipy.linalg.solve_triangular(L, flat, lower=True).reshape(modes.shape)
    return ModalBasis(
        grid=grid,
        components=tuple(components),
        component_weights=np.asarray(component_weights, float),
        mean=np.asarray(mean, float),
        modes=modes,
        energies=lam[order[:n_modes]].copy(),
        spectrum=lam[order].copy(),
    )


def _se_scale(corr: np.ndarray, step: float) -> float:
    """l of exp(-h^2 / (2 l^2)) fitted to corr at lags h = k step, k before corr < exp(-2)."""
    c = np.asarray(corr, float)
    below = np.flatnonzero(~(c > np.exp(-2.0)))
    k = int(below[0]) if below.size else c.size
    if k < 2:
        return float(step) / 2.0  # decorrelated within one step
    h = np.arange(k) * step
    (l,), _ = scipy.optimize.curve_fit(lambda h, l: np.exp(-0.5 * (h / l) ** 2), h, c[:k], p0=[h[-1]])
    return float(abs(l))


def correlation_scales(cov: StationaryCovariance, grid: Grid, n_components: int) -> dict[str, float]:
    """Squared-exponential scales (module docstring): length_m, length_alt_m, time_s, std_mps."""
    nz = grid.shape[0]
    Cv = cov.vertical
    sd = np.sqrt(np.clip(np.diag(Cv), 1e-30, None))
    R = Cv / np.outer(sd, sd)
    dz_l: list[float] = []
    rz_l: list[float] = []
    for c in range(n_components):  # same-component pairs of levels
        for i in range(nz):
            for j in range(nz):
                dz_l.append(abs(grid.z[i] - grid.z[j]))
                rz_l.append(R[c * nz + i, c * nz + j])
    dz, rz = np.array(dz_l), np.array(rz_l)
    keep = rz > np.exp(-2.0)
    (lz,), _ = scipy.optimize.curve_fit(
        lambda h, l: np.exp(-0.5 * (h / l) ** 2), dz[keep], rz[keep], p0=[float(np.ptp(grid.z)) / 4 or 1.0]
    )
    lh = 0.5 * (_se_scale(cov.corr_x, cov.dx) + _se_scale(cov.corr_y, cov.dy))
    tau = _se_scale(cov.corr_t, cov.dt) if np.isfinite(cov.dt) and cov.corr_t.size > 1 else float("inf")
    return {
        "length_m": lh,
        "length_alt_m": float(abs(lz)),
        "time_s": tau,
        "std_mps": float(np.sqrt(np.mean(np.diag(Cv)))),
    }


def stationary_training_data(train: xr.Dataset, n_modes: int | None, energy: float | None = None):
    """(basis, coefficients (n, r), times (n,) s, segment slices, covariance) of a training error
    dataset: shrunk mean, stationary covariance of the anomalies, its leading KL modes."""
    validate_dataset(train, name="training dataset")
    comps = velocity_components(train)
    X = stack_velocity(train, comps)
    grid = Grid.from_dataset(train)
    cw = dataset_component_weights(train, comps)
    segs = segments(train)
    t = np.asarray(train["time"].values, float)
    q = cw[:, None, None, None] * (grid.cell_volume / grid.volume)[None]
    mean, _ = shrunk_mean(X, segs, q)
    cov = estimate_covariance(X - mean, grid, segs, t)
    basis = kl_basis(cov, grid, comps, cw, mean, n_modes, energy)
    return basis, basis.project(X), t, segs, cov
