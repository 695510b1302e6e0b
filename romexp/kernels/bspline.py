"""The planners' tensor B-spline wind: value, Jacobian and Hessian at many points.

The 2 (r + 1) horizontal wind fields (u, v of the mean and of every mode) are ONE tensor
B-spline over (x, y, z) with coefficients ``coef`` (cx, cy, cz, r + 1, 2) on per-axis knots
(``romexp.planners.wind`` fits them). At a point p with weights e = [1, a_1..a_r]
    v_c(p) = sum_abc B_a(x) B_b(y) B_c(z) sum_j coef[a, b, c, j, c] e_j        (m/s)
and its derivatives replace B by B' or B''. Per point: the nonzero B-splines of every axis
and their derivatives (de Boor; The NURBS Book, algorithm A2.3), the (k+1)^3 local
coefficient block contracted with e first (2 outputs remain, not 2 (r + 1)), then with the
per-axis basis derivatives.

The position is clamped to the box [lo, hi] first; the derivatives carry CasADi's derivative
of ``fmin(fmax(p, lo), hi)``: factor 1 strictly inside, 1/2 on a face, 0 outside, so the
results equal those of the CasADi spline in ``WindInterpolant.function`` (tests).
"""

from __future__ import annotations

import numpy as np

from romexp.kernels._jit import njit


@njit
def _span(t, k, q):
    """The knot span mu with t[mu] <= q < t[mu + 1], clipped to [k, len(t) - k - 2]."""
    lo = 0
    hi = t.size
    while lo < hi:  # searchsorted(t, q, 'right')
        mid = (lo + hi) // 2
        if t[mid] <= q:
            lo = mid + 1
        else:
            hi = mid
    return min(max(lo - 1, k), t.size - k - 2)


@njit
def _basis_ders(t, k, q, nder, ders, ndu, left, right, a):
    """ders[d, j] = d^d B_{first + j} / dq^d (q) for d <= nder, j <= k; returns ``first``.

    ndu (>= k + 1, >= k + 1), left, right (>= k + 1,), a (2, >= k + 1): scratch (ders >= k + 1
    columns; only the first k + 1 are written). Derivatives above the
    degree are 0."""
    mu = _span(t, k, q)
    ndu[0, 0] = 1.0
    for j in range(1, k + 1):
        left[j] = q - t[mu + 1 - j]
        right[j] = t[mu + j] - q
        saved = 0.0
        for r in range(j):
            ndu[j, r] = right[r + 1] + left[j - r]  # knot differences (lower triangle)
            temp = ndu[r, j - 1] / ndu[j, r]
            ndu[r, j] = saved + right[r + 1] * temp  # basis values (upper triangle)
            saved = left[j - r] * temp
        ndu[j, j] = saved
    for i in range(nder + 1):
        for j in range(k + 1):
            ders[i, j] = 0.0
    for j in range(k + 1):
        ders[0, j] = ndu[j, k]
    top = min(nder, k)
    for r in range(k + 1):
        s1 = 0
        s2 = 1
        a[0, 0] = 1.0
        for kk in range(1, top + 1):
            d = 0.0
            rk = r - kk
            pk = k - kk
            if r >= kk:
                a[s2, 0] = a[s1, 0] / ndu[pk + 1, rk]
                d = a[s2, 0] * ndu[rk, pk]
            j1 = 1 if rk >= -1 else -rk
            j2 = kk - 1 if r - 1 <= pk else k - r
            for j in range(j1, j2 + 1):
                a[s2, j] = (a[s1, j] - a[s1, j - 1]) / ndu[pk + 1, rk + j]
                d += a[s2, j] * ndu[rk + j, pk]
            if r <= pk:
                a[s2, kk] = -a[s1, kk - 1] / ndu[pk + 1, r]
                d += a[s2, kk] * ndu[r, pk]
            ders[kk, r] = d
            s1, s2 = s2, s1
    fac = float(k)
    for kk in range(1, top + 1):
        for j in range(k + 1):
            ders[kk, j] *= fac
        fac *= k - kk
    return mu - k


@njit
def bspline_wind(P, lo, hi, E, tx, kx, ty, ky, tz, kz, coef, order):
    """Wind (n, 2) m/s, Jacobian (n, 2, 3) 1/s and Hessian (n, 2, 3, 3) 1/(m s) at the n points
    P (n, 3) m with weights E (n, r + 1), clamped to [lo, hi] (module doc); J and H have zero
    length along the points when ``order`` < 1, < 2. order <= 2."""
    n = P.shape[0]
    r1 = E.shape[1]
    v = np.empty((n, 2))
    J = np.empty((n if order >= 1 else 0, 2, 3))
    H = np.empty((n if order >= 2 else 0, 2, 3, 3))
    ks = (kx, ky, kz)
    kmax = max(kx, max(ky, kz))
    B = np.empty((3, order + 1, kmax + 1))
    ders = np.empty((order + 1, kmax + 1))
    ndu = np.empty((kmax + 1, kmax + 1))
    left = np.empty(kmax + 1)
    right = np.empty(kmax + 1)
    a = np.empty((2, kmax + 1))
    w = np.empty((kx + 1, ky + 1, kz + 1, 2))
    T = np.zeros((order + 1, order + 1, order + 1, 2))
    first = np.empty(3, dtype=np.int64)
    fac = np.empty(3)
    for p in range(n):
        for d in range(3):
            x = P[p, d]
            fac[d] = 1.0 if (x > lo[d] and x < hi[d]) else (0.5 if (x == lo[d] or x == hi[d]) else 0.0)
            xc = min(max(x, lo[d]), hi[d])
            k = ks[d]
            t = tx if d == 0 else (ty if d == 1 else tz)
            first[d] = _basis_ders(t, k, xc, order, ders, ndu, left, right, a)
            for o in range(order + 1):
                for j in range(k + 1):
                    B[d, o, j] = ders[o, j]
        fx, fy, fz = first[0], first[1], first[2]
        for ia in range(kx + 1):
            for ib in range(ky + 1):
                for ic in range(kz + 1):
                    u0 = 0.0
                    u1 = 0.0
                    for j in range(r1):
                        u0 += coef[fx + ia, fy + ib, fz + ic, j, 0] * E[p, j]
                        u1 += coef[fx + ia, fy + ib, fz + ic, j, 1] * E[p, j]
                    w[ia, ib, ic, 0] = u0
                    w[ia, ib, ic, 1] = u1
        for dx in range(order + 1):  # T[dx, dy, dz] for dx + dy + dz <= order
            for dy in range(order + 1 - dx):
                for dz in range(order + 1 - dx - dy):
                    s0 = 0.0
                    s1 = 0.0
                    for ia in range(kx + 1):
                        bx = B[0, dx, ia]
                        for ib in range(ky + 1):
                            bxy = bx * B[1, dy, ib]
                            for ic in range(kz + 1):
                                bb = bxy * B[2, dz, ic]
                                s0 += bb * w[ia, ib, ic, 0]
                                s1 += bb * w[ia, ib, ic, 1]
                    T[dx, dy, dz, 0] = s0
                    T[dx, dy, dz, 1] = s1
        for c in range(2):
            v[p, c] = T[0, 0, 0, c]
            if order >= 1:
                J[p, c, 0] = T[1, 0, 0, c] * fac[0]
                J[p, c, 1] = T[0, 1, 0, c] * fac[1]
                J[p, c, 2] = T[0, 0, 1, c] * fac[2]
            if order >= 2:
                H[p, c, 0, 0] = T[2, 0, 0, c] * fac[0] * fac[0]
                H[p, c, 1, 1] = T[0, 2, 0, c] * fac[1] * fac[1]
                H[p, c, 2, 2] = T[0, 0, 2, c] * fac[2] * fac[2]
                H[p, c, 0, 1] = H[p, c, 1, 0] = T[1, 1, 0, c] * fac[0] * fac[1]
                H[p, c, 0, 2] = H[p, c, 2, 0] = T[1, 0, 1, c] * fac[0] * fac[2]
                H[p, c, 1, 2] = H[p, c, 2, 1] = T[0, 1, 1, c] * fac[1] * fac[2]
    return v, J, H
