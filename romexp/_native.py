"""Optional compiled kernels (C, built once per machine with the system C compiler, via ctypes).

A few small loops dominate the closed loop once everything else is vectorised; they are too
sequential or too small for NumPy (its per-call overhead is the cost):
- ``cumsum_ipm``: the interior-point QP of the condensed MPC problem (``romexp.planners.mpc.
  _CumsumIPM``, the same algorithm as its NumPy version, which stays the reference and the
  fallback), ~0.5 ms instead of ~1.8 ms per QP at N = 72;
- ``bspline_wind``: the planners' B-spline wind, its Jacobian and Hessian at the N stages of a
  horizon (``romexp.planners.wind.WindInterpolant.derivatives``), ~0.05 ms instead of ~0.6 ms;
- ``quad_forecast``: n RK4 steps of da/dt = b + L a + Q(a, a) (``romexp.rom.quadratic``),
  ~0.02 ms instead of ~1 ms (CasADi SX) for 72 steps at r = 10.

The source below is compiled with ``$CC`` (default ``cc``) ``-O2 -shared -fPIC`` into
``$ROMEXP_NATIVE_DIR`` (default ``~/.cache/romexp/native``), named by a hash of the source
and flags, written atomically; later imports load the cached library. Without a compiler,
on any build or load error, or with ``ROMEXP_NATIVE=0``, ``lib()`` returns None and callers
use their NumPy/CasADi paths (a warning is logged once). No -ffast-math: the results
differ from the NumPy versions by round-off only (tests compare them).
"""

from __future__ import annotations

import ctypes
import hashlib
import logging
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

log = logging.getLogger(__name__)

SOURCE = r"""
#include <math.h>
#include <stddef.h>

static double dot(const double *a, const double *b, int n) {
    double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
    int k = 0;
    for (; k + 4 <= n; k += 4) { s0 += a[k] * b[k]; s1 += a[k+1] * b[k+1]; s2 += a[k+2] * b[k+2]; s3 += a[k+3] * b[k+3]; }
    for (; k < n; k++) s0 += a[k] * b[k];
    return (s0 + s1) + (s2 + s3);
}

/* G x for G = [I; -I; A; -A], A = c * lower-triangular ones */
static void gx(int n, double c, const double *x, double *out) {
    double acc = 0.0;
    for (int i = 0; i < n; i++) {
        acc += x[i];
        out[i] = x[i]; out[n + i] = -x[i]; out[2 * n + i] = c * acc; out[3 * n + i] = -c * acc;
    }
}

/* G' v */
static void gt(int n, double c, const double *v, double *out) {
    double acc = 0.0;
    for (int i = n - 1; i >= 0; i--) { acc += v[2 * n + i] - v[3 * n + i]; out[i] = v[i] - v[n + i] + c * acc; }
}

/* lower Cholesky factor in place (row-major), 0 on success */
static int chol(int n, double *M) {
    for (int j = 0; j < n; j++) {
        double *Mj = M + (size_t)j * n;
        double s = Mj[j] - dot(Mj, Mj, j);
        if (!(s > 0.0)) return 1;
        double d = sqrt(s), inv = 1.0 / d;
        Mj[j] = d;
        for (int i = j + 1; i < n; i++) {
            double *Mi = M + (size_t)i * n;
            Mi[j] = (Mi[j] - dot(Mi, Mj, j)) * inv;
        }
    }
    return 0;
}

static void cholsolve(int n, const double *L, double *b) {
    for (int i = 0; i < n; i++) { const double *Li = L + (size_t)i * n; b[i] = (b[i] - dot(Li, b, i)) / Li[i]; }
    for (int i = n - 1; i >= 0; i--) {
        double t = b[i];
        for (int k = i + 1; k < n; k++) t -= L[(size_t)k * n + i] * b[k];
        b[i] = t / L[(size_t)i * n + i];
    }
}

static double step_len(int m, const double *v, const double *dv) {
    double r = 0.0;
    for (int i = 0; i < m; i++) { double q = -dv[i] / v[i]; if (q > r) r = q; }
    return r <= 1.0 ? 1.0 : 1.0 / r;
}

static void assemble(int n, double c2, const double *H, const double *W, const double *d, double *M) {
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) M[(size_t)i * n + j] = H[(size_t)i * n + j] + c2 * W[i > j ? i : j];
    for (int i = 0; i < n; i++) M[(size_t)i * n + i] += d[i] + d[n + i];
}

/* min 1/2 x'Hx + g'x  s.t.  lx <= x <= ux, la <= c cumsum(x) <= ua  (Mehrotra predictor-corrector);
   returns the iteration count if converged, minus it if not, 0 on non-finite data.
   work: 11 * 4n + 4n + n * n doubles. */
int cumsum_ipm(int n, double c, const double *H, const double *g, const double *lx, const double *ux,
               const double *la, const double *ua, double tol, int max_iter, double *x, double *work) {
    int m = 4 * n;
    double *hv = work, *s = hv + m, *z = s + m, *rp = z + m, *d = rp + m, *t = d + m, *gdx = t + m,
           *ds = gdx + m, *dz = ds + m, *sz = dz + m, *zrp = sz + m, *rd = zrp + m, *W = rd + n, *rhs = W + n,
           *dx = rhs + n, *M = dx + n;
    double hmax = 0.0, gmax = 0.0, c2 = c * c;
    for (int i = 0; i < n; i++) {
        hv[i] = ux[i]; hv[n + i] = -lx[i]; hv[2 * n + i] = ua[i]; hv[3 * n + i] = -la[i]; x[i] = 0.0;
        if (!(fabs(g[i]) <= 1e300)) return 0;
        if (fabs(g[i]) > gmax) gmax = fabs(g[i]);
        for (int j = 0; j < n; j++) if (!(fabs(H[(size_t)i * n + j]) <= 1e300)) return 0;
    }
    for (int i = 0; i < m; i++) {
        if (!(fabs(hv[i]) <= 1e300)) return 0;
        if (fabs(hv[i]) > hmax) hmax = fabs(hv[i]);
        s[i] = hv[i] > 1.0 ? hv[i] : 1.0;
        z[i] = 1.0;
    }
    double hn = tol * (1.0 + hmax), gn = tol * (1.0 + gmax);
    for (int it = 1; it <= max_iter; it++) {
        gt(n, c, z, rd);
        double erd = 0.0, erp = 0.0, mu = 0.0;
        for (int i = 0; i < n; i++) {
            rd[i] += dot(H + (size_t)i * n, x, n) + g[i];
            if (fabs(rd[i]) > erd) erd = fabs(rd[i]);
        }
        gx(n, c, x, rp);
        for (int i = 0; i < m; i++) {
            rp[i] += s[i] - hv[i];
            if (fabs(rp[i]) > erp) erp = fabs(rp[i]);
            mu += s[i] * z[i];
        }
        mu /= m;
        if (erp <= hn && ((mu <= 1e-2 * tol && erd <= gn) || (mu <= 1e-4 * tol && erd <= 100 * gn))) return it;
        for (int i = 0; i < m; i++) { d[i] = z[i] / s[i]; sz[i] = s[i] * z[i]; zrp[i] = z[i] * rp[i]; }
        double acc = 0.0;
        for (int i = n - 1; i >= 0; i--) { acc += d[2 * n + i] + d[3 * n + i]; W[i] = acc; }
        assemble(n, c2, H, W, d, M);
        if (chol(n, M)) {  /* ill-conditioned near the solution: regularise once */
            assemble(n, c2, H, W, d, M);
            double mx = 0.0;
            for (int i = 0; i < n; i++) if (M[(size_t)i * n + i] > mx) mx = M[(size_t)i * n + i];
            for (int i = 0; i < n; i++) M[(size_t)i * n + i] += 1e-10 * mx;
            if (chol(n, M)) return (mu <= 1e3 * tol && erd <= 1e3 * gn && erp <= 1e3 * hn) ? it : -it;
        }
        for (int pass = 0; pass < 2; pass++) {  /* affine predictor, then centring + corrector */
            double smu = 0.0;
            if (pass == 1) {
                double ap = step_len(m, s, ds), ad = step_len(m, z, dz), mua = 0.0;
                for (int i = 0; i < m; i++) mua += (s[i] + ap * ds[i]) * (z[i] + ad * dz[i]);
                double r = (mua / m) / mu;
                smu = r * r * r * mu;
            }
            for (int i = 0; i < m; i++) t[i] = (smu - sz[i] - (pass ? ds[i] * dz[i] : 0.0) + zrp[i]) / s[i];
            gt(n, c, t, rhs);
            for (int i = 0; i < n; i++) dx[i] = -rd[i] - rhs[i];
            cholsolve(n, M, dx);
            gx(n, c, dx, gdx);
            for (int i = 0; i < m; i++) { ds[i] = -rp[i] - gdx[i]; dz[i] = t[i] + d[i] * gdx[i]; }
        }
        double ap = 0.99 * step_len(m, s, ds), ad = 0.99 * step_len(m, z, dz);
        for (int i = 0; i < n; i++) x[i] += ap * dx[i];
        for (int i = 0; i < m; i++) { s[i] += ap * ds[i]; z[i] += ad * dz[i]; }
    }
    return -max_iter;
}

/* nonzero B-splines of degree k on knots t (nt) at q and derivatives up to nder (<= 2):
   ders[(d) * (k + 1) + j] = d^d B_{first + j}(q); returns first. The NURBS Book A2.3. */
static int basis_ders(const double *t, int nt, int k, double q, int nder, double *ders) {
    int m = nt - k - 1;
    int lo = 0, hi = nt;  /* searchsorted(t, q, 'right') - 1 */
    while (lo < hi) { int mid = (lo + hi) / 2; if (t[mid] <= q) lo = mid + 1; else hi = mid; }
    int mu = lo - 1;
    if (mu < k) mu = k;
    if (mu > m - 1) mu = m - 1;
    double ndu[4][4], left[4], right[4], a[2][4];
    ndu[0][0] = 1.0;
    for (int j = 1; j <= k; j++) {
        left[j] = q - t[mu + 1 - j];
        right[j] = t[mu + j] - q;
        double saved = 0.0;
        for (int r = 0; r < j; r++) {
            ndu[j][r] = right[r + 1] + left[j - r];
            double temp = ndu[r][j - 1] / ndu[j][r];
            ndu[r][j] = saved + right[r + 1] * temp;
            saved = left[j - r] * temp;
        }
        ndu[j][j] = saved;
    }
    for (int d = 0; d <= nder; d++) for (int j = 0; j <= k; j++) ders[d * (k + 1) + j] = 0.0;
    for (int j = 0; j <= k; j++) ders[j] = ndu[j][k];
    int top = nder < k ? nder : k;
    for (int r = 0; r <= k; r++) {
        int s1 = 0, s2 = 1;
        a[0][0] = 1.0;
        for (int kk = 1; kk <= top; kk++) {
            double d = 0.0;
            int rk = r - kk, pk = k - kk;
            if (r >= kk) { a[s2][0] = a[s1][0] / ndu[pk + 1][rk]; d = a[s2][0] * ndu[rk][pk]; }
            int j1 = rk >= -1 ? 1 : -rk;
            int j2 = (r - 1 <= pk) ? kk - 1 : k - r;
            for (int j = j1; j <= j2; j++) { a[s2][j] = (a[s1][j] - a[s1][j - 1]) / ndu[pk + 1][rk + j]; d += a[s2][j] * ndu[rk + j][pk]; }
            if (r <= pk) { a[s2][kk] = -a[s1][kk - 1] / ndu[pk + 1][r]; d += a[s2][kk] * ndu[r][pk]; }
            ders[kk * (k + 1) + r] = d;
            int tmp = s1; s1 = s2; s2 = tmp;
        }
    }
    double fac = (double)k;
    for (int kk = 1; kk <= top; kk++) { for (int j = 0; j <= k; j++) ders[kk * (k + 1) + j] *= fac; fac *= (double)(k - kk); }
    return mu - k;
}

/* tensor B-spline wind (2 outputs) with per-point weights E over the r1 = r + 1 fields:
   P (n, 3) clamped positions, fac (n, 3) clamp derivative factors, coef (cx, cy, cz, r1, 2);
   v (n, 2), J (n, 2, 3), H (n, 2, 3, 3) (J, H written when order >= 1, 2). Degrees <= 3. */
void bspline_wind(int n, const double *P, const double *fac, const double *E, int r1,
                  const double *tx, int ntx, int kx, const double *ty, int nty, int ky,
                  const double *tz, int ntz, int kz, const double *coef, int cy, int cz, int order,
                  double *v, double *J, double *H) {
    double Bx[12], By[12], Bz[12], w[4][4][4][2];
    for (int p = 0; p < n; p++) {
        const double *pp = P + 3 * p, *e = E + (size_t)p * r1;
        int fx = basis_ders(tx, ntx, kx, pp[0], order, Bx);
        int fy = basis_ders(ty, nty, ky, pp[1], order, By);
        int fz = basis_ders(tz, ntz, kz, pp[2], order, Bz);
        for (int ia = 0; ia <= kx; ia++) for (int ib = 0; ib <= ky; ib++) for (int ic = 0; ic <= kz; ic++) {
            const double *cf = coef + ((size_t)((fx + ia) * cy + (fy + ib)) * cz + (fz + ic)) * r1 * 2;
            double u0 = 0.0, u1 = 0.0;
            for (int j = 0; j < r1; j++) { u0 += cf[2 * j] * e[j]; u1 += cf[2 * j + 1] * e[j]; }
            w[ia][ib][ic][0] = u0; w[ia][ib][ic][1] = u1;
        }
        /* T(dx, dy, dz) for dx + dy + dz <= order */
        double T[3][3][3][2];
        for (int dx = 0; dx <= order; dx++) for (int dy = 0; dy + dx <= order; dy++) for (int dz = 0; dz + dy + dx <= order; dz++) {
            double s0 = 0.0, s1 = 0.0;
            for (int ia = 0; ia <= kx; ia++) {
                double bx = Bx[dx * (kx + 1) + ia];
                for (int ib = 0; ib <= ky; ib++) {
                    double bxy = bx * By[dy * (ky + 1) + ib];
                    for (int ic = 0; ic <= kz; ic++) {
                        double b = bxy * Bz[dz * (kz + 1) + ic];
                        s0 += b * w[ia][ib][ic][0]; s1 += b * w[ia][ib][ic][1];
                    }
                }
            }
            T[dx][dy][dz][0] = s0; T[dx][dy][dz][1] = s1;
        }
        const double *f = fac + 3 * p;
        for (int c = 0; c < 2; c++) {
            v[2 * p + c] = T[0][0][0][c];
            if (order >= 1) {
                double *Jp = J + 6 * p + 3 * c;
                Jp[0] = T[1][0][0][c] * f[0]; Jp[1] = T[0][1][0][c] * f[1]; Jp[2] = T[0][0][1][c] * f[2];
            }
            if (order >= 2) {
                double *Hp = H + 18 * p + 9 * c;
                Hp[0] = T[2][0][0][c] * f[0] * f[0]; Hp[4] = T[0][2][0][c] * f[1] * f[1]; Hp[8] = T[0][0][2][c] * f[2] * f[2];
                Hp[1] = Hp[3] = T[1][1][0][c] * f[0] * f[1];
                Hp[2] = Hp[6] = T[1][0][1][c] * f[0] * f[2];
                Hp[5] = Hp[7] = T[0][1][1][c] * f[1] * f[2];
            }
        }
    }
}

/* da/dt = b + L a + sum_ij Qs[k,i,j] a_i a_j (Qs symmetric in i, j) */
static void qrhs(int r, const double *b, const double *L, const double *Qs, const double *a, double *out, double *aa) {
    for (int i = 0; i < r; i++) for (int j = 0; j < r; j++) aa[i * r + j] = a[i] * a[j];
    for (int k = 0; k < r; k++) out[k] = b[k] + dot(L + (size_t)k * r, a, r) + dot(Qs + (size_t)k * r * r, aa, r * r);
}

/* n steps of nsub RK4 substeps of length h from a0; out (n, r); work 6r + r*r */
void quad_forecast(int r, int n, int nsub, double h, const double *b, const double *L, const double *Qs,
                   const double *a0, double *out, double *work) {
    double *a = work, *k1 = a + r, *k2 = k1 + r, *k3 = k2 + r, *k4 = k3 + r, *tmp = k4 + r, *aa = tmp + r;
    for (int i = 0; i < r; i++) a[i] = a0[i];
    for (int s = 0; s < n; s++) {
        for (int q = 0; q < nsub; q++) {
            qrhs(r, b, L, Qs, a, k1, aa);
            for (int i = 0; i < r; i++) tmp[i] = a[i] + 0.5 * h * k1[i];
            qrhs(r, b, L, Qs, tmp, k2, aa);
            for (int i = 0; i < r; i++) tmp[i] = a[i] + 0.5 * h * k2[i];
            qrhs(r, b, L, Qs, tmp, k3, aa);
            for (int i = 0; i < r; i++) tmp[i] = a[i] + h * k3[i];
            qrhs(r, b, L, Qs, tmp, k4, aa);
            for (int i = 0; i < r; i++) a[i] = a[i] + (h / 6.0) * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
        }
        for (int i = 0; i < r; i++) out[(size_t)s * r + i] = a[i];
    }
}
"""

FLAGS = ("-O2", "-shared", "-fPIC")
_LIB: ctypes.CDLL | None = None
_TRIED = False


def _build_dir() -> Path:
    env = os.environ.get("ROMEXP_NATIVE_DIR")
    return Path(env) if env else Path.home() / ".cache" / "romexp" / "native"


def _compile(target: Path) -> None:
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        raise RuntimeError("no C compiler (cc/gcc) found")
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=target.parent) as tmp:
        src = Path(tmp) / "romexp_native.c"
        src.write_text(SOURCE)
        out = Path(tmp) / target.name
        subprocess.run([cc, *FLAGS, "-o", str(out), str(src), "-lm"], check=True, capture_output=True, timeout=120)
        os.replace(out, target)


def lib() -> ctypes.CDLL | None:
    """The compiled kernels (built on first use), or None when unavailable (see module doc)."""
    global _LIB, _TRIED
    if _TRIED:
        return _LIB
    _TRIED = True
    if os.environ.get("ROMEXP_NATIVE", "1").strip().lower() in ("0", "false", "no", "off"):
        return None
    key = hashlib.sha256((SOURCE + " ".join(FLAGS)).encode()).hexdigest()[:16]
    target = _build_dir() / f"libromexp_{key}.so"
    try:
        if not target.exists():
            _compile(target)
        so = ctypes.CDLL(str(target))
        # arrays are passed as raw addresses (``ptr``): ndpointer's per-argument checks cost
        # ~10 us each, a third of a short kernel call; callers pass C-contiguous float64 arrays
        dp = ctypes.c_void_p
        i, d = ctypes.c_int, ctypes.c_double
        so.cumsum_ipm.argtypes = [i, d, dp, dp, dp, dp, dp, dp, d, i, dp, dp]
        so.cumsum_ipm.restype = i
        so.quad_forecast.argtypes = [i, i, i, d, dp, dp, dp, dp, dp, dp]
        so.quad_forecast.restype = None
        so.bspline_wind.argtypes = [i, dp, dp, dp, i, dp, i, i, dp, i, i, dp, i, i, dp, i, i, i, dp, dp, dp]
        so.bspline_wind.restype = None
        _LIB = so
    except Exception as exc:  # no compiler, read-only home, ...: the Python paths are used
        log.warning("romexp native kernels unavailable (%s: %s); using the NumPy/CasADi paths",
                    type(exc).__name__, exc)
        _LIB = None
    return _LIB


def ptr(a: np.ndarray) -> int:
    """Address of a C-contiguous float64 array (checked), for the kernels' pointer arguments."""
    if a.dtype != np.float64 or not a.flags.c_contiguous:
        raise ValueError("native kernels need C-contiguous float64 arrays")
    return a.ctypes.data


def ipm_workspace(n: int) -> np.ndarray:
    return np.empty(11 * 4 * n + 4 * n + n * n)


def forecast_workspace(r: int) -> np.ndarray:
    return np.empty(6 * r + r * r)
