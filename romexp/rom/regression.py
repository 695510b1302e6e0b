"""Operator inference: b, L, Q fitted to projected snapshots and their time derivatives.

Model (``romexp.rom.quadratic``): da/dt = b + L a + Q(a, a). The projected training
coefficients a_k (m/s) and their time derivatives (``romexp.rom.derivatives``, inside each
contiguous segment only) give the regression

    minimize_O  (1/m) || D O^T - Adot ||^2  +  reg * sum_j s_j^2 || O_j - P_j ||^2

with data matrix D = [1, a_i, a_i a_j (i <= j)] (m, 1 + r + r(r+1)/2), the operators
O = [b, L, H] stacked by output mode (H the non-redundant quadratic coefficients), a prior
P (zero for plain operator inference, the Galerkin operators for ``romexp.rom.calibrated``)
and s_j the root mean square of column j of D. Weighting the Tikhonov term with s_j^2 makes
``reg`` dimensionless and independent of the units and amplitudes of the coefficients: in
the column-normalized problem the normal matrix has unit diagonal, and ``reg`` is the
(relative) eigenvalue level below which the data no longer determine a combination of
operator entries and the prior takes over. The non-redundant coefficient of a_i a_j (i < j)
is split evenly onto Q[k, i, j] and Q[k, j, i]: the returned Q is symmetric in (i, j).

The solution for every regularizer comes from one SVD of the normalized data matrix, so a
grid of regularizers costs one decomposition.

Written here rather than with the ``opinf`` package's Tikhonov solver: the column-normalised
weighting (a dimensionless ``reg``), the prior (calibrated Galerkin) and one SVD for a whole
grid of regularizers are what the models need; tests/rom/test_peers.py checks this
regression against ``opinf`` 0.6 where the two problems are the same.
"""

from __future__ import annotations

import numbers

import numpy as np

from romexp.rom.layout import data_matrix, pack_quadratic, unpack_quadratic


def _check_reg(reg, name: str = "reg") -> float:
    if isinstance(reg, bool) or not isinstance(reg, numbers.Real):
        raise ValueError(f"{name}={reg!r} must be a number >= 0 (relative Tikhonov weight)")
    reg = float(reg)
    if np.isnan(reg) or reg < 0:
        raise ValueError(f"{name}={reg} must be >= 0 (relative Tikhonov weight)")
    return reg


class OperatorRegression:
    """The Tikhonov-regularized regression of the module doc for one data set, any regularizer.

    ``a``, ``adot`` (m, r): coefficient samples and their time derivatives. ``prior``:
    (b, L, Q) to regularize toward (default zeros; Q in any layout with the same quadratic
    form). ``solve(reg)`` -> (b, L, Q); reg = inf returns the prior (Q symmetrized).
    """

    def __init__(self, a: np.ndarray, adot: np.ndarray, prior=None, quadratic: bool = True, affine: bool = True):
        a = np.atleast_2d(np.asarray(a, dtype=float))
        adot = np.atleast_2d(np.asarray(adot, dtype=float))
        if a.ndim != 2 or adot.shape != a.shape:
            raise ValueError(f"a {a.shape} and adot {adot.shape} must both have shape (m, r)")
        if a.shape[0] < 1:
            raise ValueError("no samples to fit the operators to (every segment shorter than 3 samples?)")
        if not (np.all(np.isfinite(a)) and np.all(np.isfinite(adot))):
            raise ValueError("a and adot must be finite")
        self.r = r = a.shape[1]
        self.quadratic, self.affine = bool(quadratic), bool(affine)
        D = data_matrix(a, quadratic, affine)
        m, p = D.shape
        s = np.sqrt(np.mean(D**2, axis=0))
        s[s == 0] = 1.0
        self.scale = s
        if prior is None:
            P = np.zeros((r, p))
        else:
            b0, L0, Q0 = (np.asarray(x, dtype=float) for x in prior)
            if b0.shape != (r,) or L0.shape != (r, r) or (quadratic and Q0.shape != (r, r, r)):
                raise ValueError(
                    f"prior (b, L, Q) has shapes {b0.shape}, {L0.shape}, {Q0.shape}; "
                    f"expected ({r},), ({r}, {r}), ({r}, {r}, {r})"
                )
            blocks = ([b0[:, None]] if affine else []) + [L0] + ([pack_quadratic(Q0)] if quadratic else [])
            P = np.concatenate(blocks, axis=1)
        self.prior = P  # (r, p), unscaled
        M = D / s / np.sqrt(m)  # normalized, unit mean-square columns
        Pn = P * s  # prior of the normalized unknowns
        Y = adot / np.sqrt(m) - M @ Pn.T  # residual target of the deviation
        U, sig, Vt = np.linalg.svd(M, full_matrices=False)
        self._sig, self._Vt, self._UtY = sig, Vt, U.T @ Y
        self._Pn = Pn
        self.rcond = max(m, p) * np.finfo(float).eps

    def solve(self, reg: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        reg = _check_reg(reg)
        if np.isinf(reg):
            On = self._Pn.T
        else:
            sig = self._sig
            if reg == 0.0:
                keep = sig > self.rcond * (sig[0] if sig.size else 0.0)
                f = np.where(keep, 1.0 / np.where(keep, sig, 1.0), 0.0)
            else:
                f = sig / (sig**2 + reg)
            On = self._Pn.T + self._Vt.T @ (f[:, None] * self._UtY)  # (p, r)
        O = (On / self.scale[:, None]).T  # (r, p) unscaled
        return self.unstack(O)

    def unstack(self, O: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        r = self.r
        k = 0
        b = np.zeros(r)
        if self.affine:
            b = O[:, 0].copy()
            k = 1
        L = O[:, k : k + r].copy()
        if self.quadratic:
            Q = unpack_quadratic(O[:, k + r :], r)
        else:
            Q = np.zeros((r, r, r))
        return b, L, Q


def fit_operators(
    a: np.ndarray, adot: np.ndarray, reg: float = 0.0, prior=None, quadratic: bool = True, affine: bool = True
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(b, L, Q) minimizing (1/m)|D O^T - adot|^2 + reg sum_j s_j^2 |O_j - prior_j|^2 (module doc).

    ``a``, ``adot`` (m, r) are coefficient samples and their time derivatives (e.g. from
    ``romexp.rom.derivatives.time_derivatives``); ``reg`` >= 0 is dimensionless (0 = least
    squares, minimum-norm deviation from the prior when underdetermined; inf = the prior).
    ``prior`` = (b, L, Q), default zeros. ``quadratic=False`` fits b, L only (Q = 0),
    ``affine=False`` fits L, Q only (b = 0). Q is returned symmetric in (i, j).
    """
    return OperatorRegression(a, adot, prior, quadratic, affine).solve(reg)


def rhs_residual(b: np.ndarray, L: np.ndarray, Q: np.ndarray, a: np.ndarray, adot: np.ndarray) -> float:
    """Relative RMS residual |adot - (b + L a + Q(a, a))| / |adot| over samples (m, r)."""
    a = np.atleast_2d(a)
    pred = b + a @ L.T + np.einsum("kij,mi,mj->mk", Q, a, a)
    return float(np.linalg.norm(np.asarray(adot) - pred) / max(float(np.linalg.norm(adot)), 1e-300))
