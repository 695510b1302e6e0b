"""The quadratic term's non-redundant layout shared by the regressions.

Q(a, a)_k = sum_{i<=j} H[k, (i, j)] a_i a_j with the r(r+1)/2 pairs i <= j in row-major
order (``numpy.triu_indices``); ``pack_quadratic``/``unpack_quadratic`` convert between the
full Q (r, r, r), symmetric in its last two axes, and H (r, r(r+1)/2).
"""

from __future__ import annotations

import numpy as np


def quadratic_pairs(r: int) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (i, j), i <= j, of the r(r+1)/2 non-redundant quadratic terms (row-major)."""
    return np.triu_indices(r)


def quadratic_features(a: np.ndarray) -> np.ndarray:
    """a_i a_j for i <= j of coefficients (..., r): (..., r(r+1)/2)."""
    a = np.asarray(a, dtype=float)
    i, j = quadratic_pairs(a.shape[-1])
    return a[..., i] * a[..., j]


def pack_quadratic(Q: np.ndarray) -> np.ndarray:
    """Non-redundant coefficients H (r, r(r+1)/2) of Q (r, r, r): Q(a, a) = H @ quadratic_features(a)."""
    Q = np.asarray(Q, dtype=float)
    r = Q.shape[0]
    i, j = quadratic_pairs(r)
    return np.where(i == j, Q[:, i, j], Q[:, i, j] + Q[:, j, i])


def unpack_quadratic(H: np.ndarray, r: int) -> np.ndarray:
    """The Q (r, r, r), symmetric in its last two axes, of non-redundant coefficients H."""
    H = np.asarray(H, dtype=float)
    i, j = quadratic_pairs(r)
    if H.shape != (r, i.size):
        raise ValueError(f"H has shape {H.shape}; expected ({r}, {i.size}) for r={r}")
    Q = np.zeros((r, r, r))
    half = np.where(i == j, 1.0, 0.5) * H
    Q[:, i, j] = half
    Q[:, j, i] = half
    return Q


def data_matrix(a: np.ndarray, quadratic: bool = True, affine: bool = True) -> np.ndarray:
    """Regression matrix [1, a, a_i a_j (i <= j)] of coefficient samples (m, r)."""
    a = np.atleast_2d(np.asarray(a, dtype=float))
    cols = []
    if affine:
        cols.append(np.ones((a.shape[0], 1)))
    cols.append(a)
    if quadratic:
        cols.append(quadratic_features(a))
    return np.concatenate(cols, axis=1)
