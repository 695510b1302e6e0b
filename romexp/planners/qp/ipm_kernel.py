"""Compiled (numba ``@njit``) primal-dual interior-point kernel of the condensed QP

    min 1/2 x'Hx + g'x   s.t.   lx <= x <= ux,   la <= c cumsum(x) <= ua

written as G x <= h with G = [I; -I; A; -A], A = c tril(ones), h = [ux; -lx; ua; -la] (m = 4n
rows; A is never formed: A x is a cumulative sum, A'y a reversed one). Mehrotra
predictor-corrector on (x, s, z), s, z > 0, from x = 0, s = max(h, 1), z = 1. Newton system
reduced to the n x n matrix M = H + G' diag(z/s) G = H + diag(d_0 + d_1) + c^2 W[max(i, j)],
W the reversed cumulative sum of d_2 + d_3, factored by an in-place Cholesky (regularised
once by 1e-10 max diag M when it fails). Steps 0.99 of the largest one keeping s, z > 0;
centring sigma = (mu_aff / mu)^3. Converged when the primal residual is <= tol (1 + |h|_inf)
and either mu <= 1e-2 tol with the dual residual <= tol (1 + |g|_inf), or mu <= 1e-4 tol with
the dual residual <= 100 tol (1 + |g|_inf) (clipped Hessians have condition numbers up to
1e8, which bounds the attainable dual residual).

The NumPy statement of the same algorithm is the test oracle (tests/planners/ipm_reference.py).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from romexp.kernels._jit import njit

_FM = {"reassoc", "contract"}  # reordered sums (vectorised dot products); NaN / inf semantics kept
BACKEND = f"numba {numba.__version__}"
"""The path the IPM runs on (recorded by ``CumsumIPM.backend_`` and the planners' stats)."""


@njit
def _gx(n, c, x, out):
    """out = G x = [x; -x; c cumsum x; -c cumsum x]."""
    acc = 0.0
    for i in range(n):
        acc += x[i]
        out[i] = x[i]
        out[n + i] = -x[i]
        out[2 * n + i] = c * acc
        out[3 * n + i] = -c * acc


@njit
def _gt(n, c, v, out):
    """out = G' v = v_0 - v_1 + c revcumsum(v_2 - v_3)."""
    acc = 0.0
    for i in range(n - 1, -1, -1):
        acc += v[2 * n + i] - v[3 * n + i]
        out[i] = v[i] - v[n + i] + c * acc


@njit
def _step_len(v, dv):
    """Largest step in (0, 1] keeping v + alpha dv >= 0 (v > 0)."""
    r = 0.0
    for i in range(v.size):
        q = -dv[i] / v[i]
        if q > r:
            r = q
    return 1.0 if r <= 1.0 else 1.0 / r


@njit
def _assemble(n, c2, H, W, d, M):
    for i in range(n):
        for j in range(n):
            M[i, j] = H[i, j] + c2 * W[max(i, j)]
        M[i, i] += d[i] + d[n + i]


@njit(fastmath=_FM)
def _chol(n, M):
    """Lower Cholesky factor in place (the strict upper triangle is left as is); False if not PD."""
    for j in range(n):
        s = M[j, j]
        for k in range(j):
            s -= M[j, k] * M[j, k]
        if not s > 0.0:
            return False
        dj = math.sqrt(s)
        M[j, j] = dj
        inv = 1.0 / dj
        for i in range(j + 1, n):
            t = M[i, j]
            for k in range(j):
                t -= M[i, k] * M[j, k]
            M[i, j] = t * inv
    return True


@njit(fastmath=_FM)
def _cholsolve(n, L, b):
    """b <- (L L')^-1 b: forward substitution by rows of L, back substitution by rows of L too."""
    for i in range(n):
        t = b[i]
        for k in range(i):
            t -= L[i, k] * b[k]
        b[i] = t / L[i, i]
    for i in range(n - 1, -1, -1):
        b[i] /= L[i, i]
        bi = b[i]
        for k in range(i):
            b[k] -= L[i, k] * bi


@njit(fastmath=_FM)
def cumsum_ipm(H, g, lx, ux, la, ua, c, tol, max_iter, x):
    """Solve the QP into x (n,); returns the iteration count if converged, minus it if not,
    0 on non-finite data (x = 0 then)."""
    n = g.size
    m = 4 * n
    hv = np.empty(m)
    for i in range(n):
        hv[i] = ux[i]
        hv[n + i] = -lx[i]
        hv[2 * n + i] = ua[i]
        hv[3 * n + i] = -la[i]
        x[i] = 0.0
    gmax = 0.0
    for i in range(n):
        if not abs(g[i]) <= 1e300:
            return 0
        gmax = max(gmax, abs(g[i]))
        for j in range(n):
            if not abs(H[i, j]) <= 1e300:
                return 0
    hmax = 0.0
    s = np.empty(m)
    z = np.ones(m)
    for i in range(m):
        if not abs(hv[i]) <= 1e300:
            return 0
        hmax = max(hmax, abs(hv[i]))
        s[i] = max(hv[i], 1.0)
    hn = tol * (1.0 + hmax)
    gn = tol * (1.0 + gmax)
    c2 = c * c
    rd, rp, d = np.empty(n), np.empty(m), np.empty(m)
    t, gdx, ds, dz = np.empty(m), np.empty(m), np.empty(m), np.empty(m)
    W, rhs, dx = np.empty(n), np.empty(n), np.empty(n)
    M = np.empty((n, n))
    for it in range(1, max_iter + 1):
        _gt(n, c, z, rd)
        erd = 0.0
        for i in range(n):
            acc = 0.0
            for j in range(n):
                acc += H[i, j] * x[j]
            rd[i] += acc + g[i]
            erd = max(erd, abs(rd[i]))
        _gx(n, c, x, rp)
        erp = 0.0
        mu = 0.0
        for i in range(m):
            rp[i] += s[i] - hv[i]
            erp = max(erp, abs(rp[i]))
            mu += s[i] * z[i]
        mu /= m
        if erp <= hn and ((mu <= 1e-2 * tol and erd <= gn) or (mu <= 1e-4 * tol and erd <= 100.0 * gn)):
            return it
        for i in range(m):
            d[i] = z[i] / s[i]
        acc = 0.0
        for i in range(n - 1, -1, -1):
            acc += d[2 * n + i] + d[3 * n + i]
            W[i] = acc
        _assemble(n, c2, H, W, d, M)
        if not _chol(n, M):  # ill-conditioned near the solution: regularise once
            _assemble(n, c2, H, W, d, M)
            mx = 0.0
            for i in range(n):
                mx = max(mx, M[i, i])
            for i in range(n):
                M[i, i] += 1e-10 * mx
            if not _chol(n, M):
                return it if (mu <= 1e3 * tol and erd <= 1e3 * gn and erp <= 1e3 * hn) else -it
        smu = 0.0
        for npass in range(2):  # affine predictor, then centring + Mehrotra corrector
            if npass == 1:
                ap, ad = _step_len(s, ds), _step_len(z, dz)
                mua = 0.0
                for i in range(m):
                    mua += (s[i] + ap * ds[i]) * (z[i] + ad * dz[i])
                r = (mua / m) / mu
                smu = r * r * r * mu
            for i in range(m):
                corr = ds[i] * dz[i] if npass == 1 else 0.0
                t[i] = (smu - s[i] * z[i] - corr + z[i] * rp[i]) / s[i]
            _gt(n, c, t, rhs)
            for i in range(n):
                dx[i] = -rd[i] - rhs[i]
            _cholsolve(n, M, dx)
            _gx(n, c, dx, gdx)
            for i in range(m):
                ds[i] = -rp[i] - gdx[i]
                dz[i] = t[i] + d[i] * gdx[i]
        ap, ad = 0.99 * _step_len(s, ds), 0.99 * _step_len(z, dz)
        for i in range(n):
            x[i] += ap * dx[i]
        for i in range(m):
            s[i] += ap * ds[i]
            z[i] += ad * dz[i]
    return -max_iter
