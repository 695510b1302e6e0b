"""Linear (affine) flow model from dynamic mode decomposition of the POD coefficients.

Snapshot pairs (a_k, a_{k+1}) are taken inside each contiguous segment only (a pair across
a gap or across the start of an independent run is not a step of the dynamics), at the
common sampling step dt. The discrete map is fitted by least squares,

    a_{k+1} = A a_k + c          (c = 0 when ``affine=False``),

i.e. [A c] = Y X^+ with the snapshots augmented by a constant 1 (exact DMD: with full rank
the exact-DMD operator Y V Sigma^-1 U* is this least-squares operator). With ``rank = k``
smaller than the number of modes r, the coefficients are first projected on their k leading
left singular vectors U_k (projected DMD); the fitted map acts in that subspace and the
orthogonal complement (weak directions the rank drops) is frozen: L = U_k L_k U_k^T.

Continuous generator. The augmented map K = [[A, c], [0, 1]] is the flow map over dt of
d/dt [a; 1] = G [a; 1] with G = logm(K) / dt = [[L, b], [0, 0]] (``scipy.linalg.logm``,
real part: for a real K without negative real eigenvalues logm is real; a negative real
eigenvalue — a period-2dt oscillation — has no real logarithm and loses its rotation). So
da/dt = b + L a, Q = 0, and exp(L dt) = A, with b reproducing c.

Stabilization (``stabilize=True``): eigenvalues of A with |lambda| > 1 are scaled onto the
unit circle (growing modes become neutral), and eigenvalues with |lambda| below
exp(-2.5 dt / max_substep_s) are raised to it: log|lambda| / dt is then >= -2.5 /
max_substep_s, inside the real stability interval of the RK4 substeps of
``QuadraticROM`` (-2.785), so nearly annihilated modes do not make the integrator blow up.
A is rebuilt from its (modified) eigen-decomposition before the logarithm; c is kept.
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import xarray as xr

from romexp.rom.opinf import projected_training_data
from romexp.rom.params import check_integration, check_truncation
from romexp.rom.quadratic import QuadraticROM

RK4_MARGIN = 2.5
"""|Re(omega)| * max_substep_s kept below this (RK4's real stability limit is ~2.785)."""


@dataclass
class DMDFit:
    """Result of ``fit_dmd``: generator (b, L), discrete map (A, c), eigenvalues of A."""

    b: np.ndarray
    L: np.ndarray
    A: np.ndarray
    c: np.ndarray
    dt: float
    eigenvalues: np.ndarray
    eigenvalues_raw: np.ndarray
    n_stabilized: int
    rank: int


def snapshot_pairs(a: np.ndarray, segs: Sequence[slice] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(X, Y) (m, r): consecutive samples a_k, a_{k+1} inside each segment."""
    a = np.asarray(a, dtype=float)
    segs = [slice(0, a.shape[0])] if segs is None else segs
    xs, ys = [], []
    for s in segs:
        seg = a[s]
        if seg.shape[0] >= 2:
            xs.append(seg[:-1])
            ys.append(seg[1:])
    if not xs:
        raise ValueError("no segment has 2 samples: DMD needs snapshot pairs inside segments")
    return np.concatenate(xs), np.concatenate(ys)


def sampling_step(t: np.ndarray, segs: Sequence[slice], rtol: float = 1e-6) -> float:
    """The common step (s) of the pairs inside segments; ValueError if the steps differ."""
    t = np.asarray(t, dtype=float)
    steps = np.concatenate([np.diff(t[s]) for s in segs if s.stop - s.start >= 2] or [np.empty(0)])
    if steps.size == 0:
        raise ValueError("no segment has 2 samples: DMD needs snapshot pairs inside segments")
    dt = float(np.median(steps))
    if not dt > 0 or np.any(np.abs(steps - dt) > rtol * dt):
        raise ValueError(
            f"DMD needs one sampling step inside segments; steps range from "
            f"{steps.min()} to {steps.max()} s (resample the data uniformly)"
        )
    return dt


def _stabilize(A: np.ndarray, floor: float) -> tuple[np.ndarray, np.ndarray, int]:
    lam, V = np.linalg.eig(A)
    mag = np.abs(lam)
    new = lam.copy()
    hi = mag > 1.0 + 1e-12
    lo = mag < floor
    new[hi] = lam[hi] / mag[hi]
    # zero eigenvalues get the positive real floor, others keep their phase
    new[lo] = np.where(mag[lo] > 0, lam[lo] / np.where(mag[lo] > 0, mag[lo], 1.0), 1.0) * floor
    n = int(np.count_nonzero(hi | lo))
    if n == 0:
        return A, lam, 0
    A_new = np.real(V @ np.diag(new) @ np.linalg.inv(V))
    return A_new, np.linalg.eigvals(A_new), n


def fit_dmd(
    a: np.ndarray,
    dt: float,
    segs: Sequence[slice] | None = None,
    rank: int | None = None,
    affine: bool = True,
    stabilize: bool = True,
    max_substep_s: float = 600.0,
) -> DMDFit:
    """DMD of coefficient trajectories ``a`` (n, r) sampled every ``dt`` s, pairs inside ``segs``."""
    X, Y = snapshot_pairs(a, segs)
    m, r = X.shape
    if rank is None or rank >= r:
        U = np.eye(r)
        k = r
    else:
        U = np.linalg.svd(X.T, full_matrices=False)[0][:, :rank]
        k = int(rank)
    Xz, Yz = X @ U, Y @ U
    Z = np.concatenate([Xz, np.ones((m, 1))], axis=1) if affine else Xz
    W = np.linalg.lstsq(Z, Yz, rcond=None)[0]  # Yz = Z W
    Az = W[:k].T
    cz = W[k] if affine else np.zeros(k)
    lam_raw = np.linalg.eigvals(Az)
    n_stab = 0
    if stabilize:
        Az, lam, n_stab = _stabilize(Az, float(np.exp(-RK4_MARGIN * dt / max_substep_s)))
    else:
        lam = lam_raw
    K = np.zeros((k + 1, k + 1))
    K[:k, :k], K[:k, k], K[k, k] = Az, cz, 1.0
    with np.errstate(all="ignore"):
        G = scipy.linalg.logm(K)
    G = np.real(np.asarray(G)) / dt
    if not np.all(np.isfinite(G)):
        raise ValueError(
            "the DMD map is singular (an eigenvalue is 0), so it has no continuous "
            "generator; use stabilize=True or a smaller rank"
        )
    Lz, bz = G[:k, :k], (G[:k, k] if affine else np.zeros(k))
    L = U @ Lz @ U.T
    b = U @ bz
    A = U @ Az @ U.T + (np.eye(r) - U @ U.T)
    c = U @ cz
    return DMDFit(
        b=b, L=L, A=A, c=c, dt=float(dt), eigenvalues=lam, eigenvalues_raw=lam_raw, n_stabilized=n_stab, rank=k
    )


class DMDModel(QuadraticROM):
    """POD basis of the training snapshots and the affine DMD generator of its coefficients.

    n_modes, energy: POD truncation (``romexp.rom.pod.fit_pod``).
    rank: DMD truncation rank (None = n_modes: exact DMD of all coefficients).
    affine: fit a constant term c (and so b); False = a_{k+1} = A a_k, b = 0.
    stabilize: clip the eigenvalues of A into [exp(-2.5 dt / max_substep_s), 1] (module doc).
    max_substep_s, bound_factor: RK4 substep and blow-up bound of ``QuadraticROM``.

    After ``fit``: ``basis_``, ``b_``, ``L_``, ``Q_`` (zeros), ``train_coeffs_``, ``dmd_``
    (the ``DMDFit``: A, c, eigenvalues before/after stabilization), ``dt_`` (data step, s).
    """

    def __init__(
        self,
        n_modes: int | None = 10,
        energy: float | None = None,
        rank: int | None = None,
        affine: bool = True,
        stabilize: bool = True,
        max_substep_s: float = 600.0,
        bound_factor: float = 3.0,
    ):
        check_truncation(n_modes, energy)
        if rank is not None and (isinstance(rank, bool) or not isinstance(rank, numbers.Integral) or rank < 1):
            raise ValueError(f"rank={rank!r}: must be a positive integer (<= the number of modes) or None")
        for name, v in (("affine", affine), ("stabilize", stabilize)):
            if not isinstance(v, (bool, np.bool_)):
                raise ValueError(f"{name}={v!r}: must be true or false")
        self.n_modes_requested = n_modes
        self.energy = energy
        self.rank = rank
        self.affine = bool(affine)
        self.stabilize = bool(stabilize)
        self.max_substep_s, self.bound_factor = check_integration(max_substep_s, bound_factor)

    def fit(self, train: xr.Dataset) -> DMDModel:
        self.basis_, coeffs, t, segs = projected_training_data(train, self.n_modes_requested, self.energy)
        r = self.basis_.n_modes
        if self.rank is not None and self.rank > r:
            raise ValueError(f"rank={self.rank} exceeds the number of POD modes ({r}); allowed 1..{r}")
        self.dt_ = sampling_step(t, segs)
        self.dmd_ = fit_dmd(coeffs, self.dt_, segs, self.rank, self.affine, self.stabilize, self.max_substep_s)
        self.b_, self.L_ = self.dmd_.b, self.dmd_.L
        self.Q_ = np.zeros((r, r, r))
        self.train_coeffs_ = coeffs
        self._set_bound(coeffs)
        self._fit_statistics(train)
        return self
