"""NumPy references (test oracles) of the compiled kernels in romexp.kernels.

Written independently of the kernels' loops: vectorised NumPy (einsum, matmul), the form the
package used before the kernels; the tests compare the numba kernels with these to round-off.

- ``rk4_*``: RK4 of da/dt = b + L a + Q(a, a) with the full (r, r, r) sum (not the kernels'
  fused distinct-product operator), its Jacobian by the chain rule, the guard, the forecast;
- ``basis_derivatives`` / ``spline_wind``: the B-spline wind with the per-point basis of
  The NURBS Book A2.3 vectorised over the points and batched matmul contractions.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np


# ------------------------------------------------------------------ RK4 of quadratic dynamics
def rhs(b, L, Qs, a):
    return b + L @ a + np.einsum("kij,i,j->k", Qs, a, a)


def rhs_jacobian(L, Qs, a):
    return L + 2.0 * np.einsum("kmj,j->km", Qs, a)


def rk4_step(b, L, Qs, a, h):
    k1 = rhs(b, L, Qs, a)
    k2 = rhs(b, L, Qs, a + 0.5 * h * k1)
    k3 = rhs(b, L, Qs, a + 0.5 * h * k2)
    k4 = rhs(b, L, Qs, a + h * k3)
    return a + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)


def rk4_step_jacobian(b, L, Qs, a, h):
    eye = np.eye(a.size)
    k1, J1 = rhs(b, L, Qs, a), rhs_jacobian(L, Qs, a)
    a2 = a + 0.5 * h * k1
    k2 = rhs(b, L, Qs, a2)
    J2 = rhs_jacobian(L, Qs, a2) @ (eye + 0.5 * h * J1)
    a3 = a + 0.5 * h * k2
    k3 = rhs(b, L, Qs, a3)
    J3 = rhs_jacobian(L, Qs, a3) @ (eye + 0.5 * h * J2)
    a4 = a + h * k3
    k4 = rhs(b, L, Qs, a4)
    J4 = rhs_jacobian(L, Qs, a4) @ (eye + h * J3)
    return a + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4), eye + (h / 6.0) * (J1 + 2 * J2 + 2 * J3 + J4)


def guard(a, bound):
    """(guarded a, 0 untouched | 1 scaled | 2 reset)."""
    if not np.all(np.isfinite(a)):
        return np.zeros_like(a), 2
    n = float(np.linalg.norm(a))
    if n > bound:
        return a * (bound / n), 1
    return a, 0


def step_with_jacobian(b, L, Qs, a, nsub, h):
    J = np.eye(a.size)
    for _ in range(nsub):
        a, Js = rk4_step_jacobian(b, L, Qs, a, h)
        J = Js @ J
    return a, J


def forecast(b, L, Qs, a0, n, nsub, h, bound):
    """(n + 1, r) guarded forecast and the number of blow-ups."""
    out = np.empty((n + 1, np.size(a0)))
    out[0] = a0
    blowups = 0
    with np.errstate(over="ignore", invalid="ignore"):
        for i in range(n):
            a = out[i]
            for _ in range(nsub):
                a = rk4_step(b, L, Qs, a, h)
            out[i + 1], acted = guard(a, bound)
            blowups += acted > 0
    return out, blowups


def substeps(dt, max_substep_s):
    n = max(1, math.ceil(abs(dt) / max_substep_s - 1e-9))
    return n, dt / n


# ------------------------------------------------------------------ tensor B-spline wind
def basis_derivatives(t: np.ndarray, k: int, q: np.ndarray, nder: int) -> tuple[np.ndarray, np.ndarray]:
    """Nonzero B-splines of degree ``k`` on knots ``t`` at points ``q`` (n,) and their derivatives (NumPy).

    Returns (first, ders): ``first`` (n,) the index of the first nonzero basis function, and
    ``ders`` (nder + 1, n, k + 1) with ders[d, p, j] = d^d B_{first_p + j} / dq^d at q_p
    (The NURBS Book, algorithm A2.3, vectorised over the points; derivatives above the degree
    are 0). Points are expected inside [t[k], t[-k-1]] (the caller clamps).
    """
    t = np.asarray(t, float)
    q = np.asarray(q, float)
    n = q.size
    m = t.size - k - 1
    mu = np.clip(np.searchsorted(t, q, side="right") - 1, k, m - 1)
    ders = np.zeros((nder + 1, n, k + 1))
    # ndu[j][r]: basis values (upper triangle incl. diagonal) and knot differences (lower)
    ndu = [[None] * (k + 1) for _ in range(k + 1)]
    ndu[0][0] = np.ones(n)
    left = [None] * (k + 1)
    right = [None] * (k + 1)
    for j in range(1, k + 1):
        left[j] = q - t[mu + 1 - j]
        right[j] = t[mu + j] - q
        saved = np.zeros(n)
        for r in range(j):
            ndu[j][r] = right[r + 1] + left[j - r]
            temp = ndu[r][j - 1] / ndu[j][r]
            ndu[r][j] = saved + right[r + 1] * temp
            saved = left[j - r] * temp
        ndu[j][j] = saved
    for j in range(k + 1):
        ders[0, :, j] = ndu[j][k]
    top = min(nder, k)
    for r in range(k + 1):
        a = [[None] * (k + 1) for _ in range(2)]
        s1, s2 = 0, 1
        a[0][0] = np.ones(n)
        for kk in range(1, top + 1):
            d = np.zeros(n)
            rk, pk = r - kk, k - kk
            if r >= kk:
                a[s2][0] = a[s1][0] / ndu[pk + 1][rk]
                d = a[s2][0] * ndu[rk][pk]
            j1 = 1 if rk >= -1 else -rk
            j2 = kk - 1 if r - 1 <= pk else k - r
            for j in range(j1, j2 + 1):
                a[s2][j] = (a[s1][j] - a[s1][j - 1]) / ndu[pk + 1][rk + j]
                d = d + a[s2][j] * ndu[rk + j][pk]
            if r <= pk:
                a[s2][kk] = -a[s1][kk - 1] / ndu[pk + 1][r]
                d = d + a[s2][kk] * ndu[r][pk]
            ders[kk, :, r] = d
            s1, s2 = s2, s1
    fac = float(k)
    for kk in range(1, top + 1):
        ders[kk] *= fac
        fac *= k - kk
    return mu - k, ders


def _tensor(sp: SimpleNamespace, Pc: np.ndarray, fac: np.ndarray, E: np.ndarray, order: int):
    n = Pc.shape[0]
    _cx, cy, cz = sp.coef.shape[:3]
    firsts, bases = [], []
    for d in range(3):
        f, B = basis_derivatives(sp.knots[d], sp.degree[d], Pc[:, d], order)
        firsts.append(f)
        bases.append(B)
    kx, ky, kz = (k + 1 for k in sp.degree)
    o = order + 1
    # gather order (z, x, y) so that every contraction below is a batched matmul
    iz = firsts[2][:, None] + np.arange(kz)
    ix = firsts[0][:, None] + np.arange(kx)
    iy = firsts[1][:, None] + np.arange(ky)
    flat = ((ix[:, None, :, None] * cy + iy[:, None, None, :]) * cz + iz[:, :, None, None]).reshape(-1)
    blocks = sp._coef_t[flat].reshape(n, kz * kx * ky * 2, sp.n_modes + 1)  # rows (z, x, y, d)
    loc = np.matmul(blocks, E[:, :, None]).reshape(n, kz, kx, ky, 2)
    loc = loc.transpose(0, 1, 2, 4, 3).reshape(n, kz, kx * 2 * ky)  # (n, z, [x, d, y])
    Bx, By, Bz = (np.ascontiguousarray(B.transpose(1, 0, 2)) for B in bases)  # (n, o, k + 1)
    T = np.matmul(Bz, loc).reshape(n, o * kx * 2, ky)  # (n, [z, x, d], y)
    T = np.matmul(T, By.transpose(0, 2, 1)).reshape(n, o, kx, 2 * o)  # (n, z, x, [d, y])
    T = np.matmul(Bx, T.transpose(0, 2, 1, 3).reshape(n, kx, o * 2 * o))  # (n, x, [z, d, y])
    T = T.reshape(n, o, o, 2, o).transpose(1, 4, 2, 0, 3)  # (x, y, z, n, d)
    v = T[0, 0, 0]
    if order < 1:
        return v, None, None
    J = np.stack([T[1, 0, 0], T[0, 1, 0], T[0, 0, 1]], axis=-1) * fac[:, None, :]
    if order < 2:
        return v, J, None
    H = np.empty((n, 2, 3, 3))
    idx = {
        (0, 0): (2, 0, 0),
        (1, 1): (0, 2, 0),
        (2, 2): (0, 0, 2),
        (0, 1): (1, 1, 0),
        (0, 2): (1, 0, 1),
        (1, 2): (0, 1, 1),
    }
    for (i, j), o in idx.items():
        h = T[o] * (fac[:, i] * fac[:, j])[:, None]
        H[:, :, i, j] = h
        H[:, :, j, i] = h
    return v, J, H


def spline_wind(knots, degree, coef, lo, hi, P, E, order):
    """(v, J, H) of the clamped B-spline wind (None for orders not asked), vectorised NumPy."""
    P = np.atleast_2d(np.asarray(P, float))
    E = np.atleast_2d(np.asarray(E, float))
    Pc = np.minimum(np.maximum(P, lo), hi)
    fac = np.where((P > lo) & (P < hi), 1.0, np.where((P == lo) | (P == hi), 0.5, 0.0))
    c = np.asarray(coef, float)
    coef_t = np.ascontiguousarray(c.reshape(-1, c.shape[3], 2).transpose(0, 2, 1))
    sp = SimpleNamespace(knots=knots, degree=degree, coef=c, n_modes=c.shape[3] - 1, _coef_t=coef_t)
    return _tensor(sp, Pc, fac, E, order)
