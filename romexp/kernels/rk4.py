"""RK4 of quadratic reduced-order dynamics, its exact Jacobian, and the blow-up guard.

    da/dt = f(a) = b + L a + Q(a, a),    Q(a, a)_k = sum_ij Qs[k, i, j] a_i a_j
with b (r,) m s-2, L (r, r) 1/s and Qs (r, r, r) 1/m the quadratic operator symmetrised in
(i, j). The kernels take f as b and one fused operator M = [L | Qu] on the r (r + 1) / 2
distinct products (``fused_operator``); the Jacobian also takes L and Qs flattened (r, r * r).
One step of length dt is ``nsub`` classical RK4 substeps of length h = dt / nsub, then the guard.
Callers: ``romexp.rom.quadratic.QuadraticROM``.

The guard (after every step): a non-finite state is reset to 0, a state with |a| > bound is
scaled back onto the bound; both count as a blow-up.

The Jacobian d a(t + dt) / d a(t) is the exact derivative of the integrator (chain rule
through the four stages, with df/da = L + 2 Qs a), not a finite difference.
"""

from __future__ import annotations

import math

import numpy as np

from romexp.kernels._jit import njit


def fused_operator(L: np.ndarray, Qs: np.ndarray) -> np.ndarray:
    """M = [L | Qu] (r, r + r (r + 1) / 2): f(a) = b + M z(a), z = [a, (a_i a_j)_{i <= j}],
    Qu[k, (i, j)] = Qs[k, i, j] for i = j and 2 Qs[k, i, j] for i < j (the distinct products of
    the symmetric quadratic term, half the work of the full sum). Qs (r, r, r) symmetric in (i, j).
    A linear model (Qs = 0, e.g. ``romexp.rom.ar1``) gets M = L alone: the kernels then skip the
    products (the same numbers: the skipped terms are exact zeros), r / (r + r (r + 1) / 2) of the work."""
    r = L.shape[0]
    if not np.any(Qs):
        return np.ascontiguousarray(L, dtype=np.float64)
    iu, ju = np.triu_indices(r)
    Qu = np.where((iu == ju)[None, :], Qs[:, iu, ju], 2.0 * Qs[:, iu, ju])
    return np.ascontiguousarray(np.hstack([L, Qu]), dtype=np.float64)


@njit
def _rhs(b, M, x, out, row, z):
    """out[row] = f(x) = b + M z(x) (``fused_operator``); z (M.shape[1],) scratch (r: linear, no products)."""
    r = x.size
    m = r
    quadratic = M.shape[1] > r
    for i in range(r):
        z[i] = x[i]
        if quadratic:
            for j in range(i, r):
                z[m] = x[i] * x[j]
                m += 1
    n = z.size
    n4 = n // 4 * 4
    for k in range(r):
        s0 = 0.0  # four partial sums: instruction-level parallelism without -ffast-math
        s1 = 0.0
        s2 = 0.0
        s3 = 0.0
        for q in range(0, n4, 4):
            s0 += M[k, q] * z[q]
            s1 += M[k, q + 1] * z[q + 1]
            s2 += M[k, q + 2] * z[q + 2]
            s3 += M[k, q + 3] * z[q + 3]
        for q in range(n4, n):
            s0 += M[k, q] * z[q]
        out[row, k] = b[k] + ((s0 + s1) + (s2 + s3))


@njit
def guard(a, bound):
    """The blow-up guard, in place: 0 untouched, 1 scaled onto ``bound``, 2 non-finite reset to 0."""
    r = a.size
    big = 0.0
    for i in range(r):
        if not math.isfinite(a[i]):
            for j in range(r):
                a[j] = 0.0
            return 2
        big = max(big, abs(a[i]))
    if big == 0.0:
        return 0
    s = 0.0
    for i in range(r):  # scaled: no overflow of the squares for a large finite state
        s += (a[i] / big) ** 2
    norm = big * math.sqrt(s)
    if norm > bound:
        f = bound / norm
        for i in range(r):
            a[i] *= f
        return 1
    return 0


@njit
def _rk4_stages(b, M, a, h, K, x, z):
    """The four RK4 stage slopes K (4, r) of the substep a -> a + h sum_s w_s K_s / 6."""
    r = a.size
    for st in range(4):  # (a loop, not a literal stage index: one compiled _rhs, not two)
        if st == 0:
            for i in range(r):
                x[i] = a[i]
        else:
            c = h if st == 3 else 0.5 * h
            for i in range(r):
                x[i] = a[i] + c * K[st - 1, i]
        _rhs(b, M, x, K, st, z)


@njit
def quad_forecast(b, M, a0, n, nsub, h, bound):
    """(n + 1, r): a0, then n guarded steps of ``nsub`` RK4 substeps of length h; and the
    number of blow-ups the guard caught. M: ``fused_operator(L, Qs)``."""
    r = a0.size
    out = np.empty((n + 1, r))
    a = np.empty(r)
    K = np.empty((4, r))
    x = np.empty(r)
    z = np.empty(M.shape[1])
    for i in range(r):  # loops, not slice assignments: those cost seconds of numba compile time
        a[i] = a0[i]
        out[0, i] = a0[i]
    blowups = 0
    for s in range(n):
        for _ in range(nsub):
            _rk4_stages(b, M, a, h, K, x, z)
            for i in range(r):
                a[i] += (h / 6.0) * (K[0, i] + 2.0 * K[1, i] + 2.0 * K[2, i] + K[3, i])
        if guard(a, bound) != 0:
            blowups += 1
        for i in range(r):
            out[s + 1, i] = a[i]
    return out, blowups


@njit
def quad_step_jacobian(b, M, L, Qs, a0, nsub, h):
    """a(t + dt) from a0 by ``nsub`` RK4 substeps of length h (no guard) and its exact Jacobian
    d a(t + dt) / d a0 (r, r). M: ``fused_operator(L, Qs)``; Qs flattened (r, r * r).

    Stage s of a substep from a: x_s = a + c_s K_{s-1} (c = 0, h/2, h/2, h), K_s = f(x_s), and
    dK_s/da = f'(x_s) (I + c_s dK_{s-1}/da) with f'(x)[k, m] = L[k, m] + 2 sum_j Qs[k, m, j] x_j;
    the substep's Jacobian is I + h (dK_0 + 2 dK_1 + 2 dK_2 + dK_3) / 6. A linear model passes
    M = L and Qs (r, 0): f' = L."""
    r = a0.size
    a = np.empty(r)
    J = np.zeros((r, r))
    for i in range(r):
        a[i] = a0[i]
        J[i, i] = 1.0
    K = np.empty((4, r))
    DK = np.empty((4, r, r))
    x = np.empty(r)
    z = np.empty(M.shape[1])
    F = np.empty((r, r))
    S = np.empty((r, r))
    for _ in range(nsub):
        for st in range(4):
            c = 0.0 if st == 0 else (h if st == 3 else 0.5 * h)
            for i in range(r):
                x[i] = a[i] if st == 0 else a[i] + c * K[st - 1, i]
            _rhs(b, M, x, K, st, z)
            for k in range(r):  # F = f'(x)
                for m in range(r):
                    acc = 0.0
                    if Qs.shape[1] > 0:
                        for j in range(r):
                            acc += Qs[k, m * r + j] * x[j]
                    F[k, m] = L[k, m] + 2.0 * acc
            for i in range(r):  # DK[st] = F (I + c DK[st - 1])
                for j in range(r):
                    acc = F[i, j]
                    if st > 0:
                        for m in range(r):
                            acc += c * F[i, m] * DK[st - 1, m, j]
                    DK[st, i, j] = acc
        for i in range(r):
            a[i] += (h / 6.0) * (K[0, i] + 2.0 * K[1, i] + 2.0 * K[2, i] + K[3, i])
        for i in range(r):  # S = substep Jacobian, then J <- S J
            for j in range(r):
                S[i, j] = (h / 6.0) * (DK[0, i, j] + 2.0 * DK[1, i, j] + 2.0 * DK[2, i, j] + DK[3, i, j])
            S[i, i] += 1.0
        for i in range(r):
            for j in range(r):
                acc = 0.0
                for m in range(r):
                    acc += S[i, m] * J[m, j]
                F[i, j] = acc
        for i in range(r):
            for j in range(r):
                J[i, j] = F[i, j]
    return a, J
