"""A smooth CasADi interpolant of the horizontal wind of a modal basis, built once per run.

The planners need the predicted horizontal wind
    v_pred(x, t_k+i) = ubar_h(x) + sum_j a_j phi_h,j(x)          (paper eq. vpred, (u, v) only)
and its first and second derivatives along the horizon. A trilinear interpolant has kinked
gradients at every grid plane, which stalls Newton-type solvers; here the 2 (r + 1) fields
(u, v of the mean and of every mode; a w component is ignored) are represented by ONE
tensor-product B-spline over the (x, y, z) grid axes: cubic by default (an axis with fewer
than 4 points gets degree n - 1), not-a-knot, interpolating the grid values exactly and
reproducing polynomials of the degree exactly, so it is C2 with continuous gradients
across grid planes.

Coefficients are fitted here axis by axis (the tensor-product interpolation problem is
separable) with scipy's not-a-knot knots and one small collocation solve per axis: ~50 ms
for 32x32x16 with r = 10; ``casadi.interpolant('bspline')`` solves the same problem as one
big sparse system and needed ~40 s. The value layout CasADi expects (output index fastest,
then x, then y, then z, i.e. Fortran order over (m, nx, ny, nz)) is the C order of an array
(nz, ny, nx, m); the tests check it on fields that differ along every axis. The spline is a
CasADi ``Function.bspline`` (an MX node without SX expansion), wrapped with
``never_inline`` so that SX graphs embed it as one call node; its derivatives are B-splines
of derived coefficients, built by CasADi when first differentiated.

Outside the grid box the position is clamped to the box (per axis, ``fmin``/``fmax``) before
the spline is evaluated, so the wind is continued constantly along the outward normal and
its derivative across the box faces is zero; the true wind of ``romexp.sim.truth`` is
clamped the same way. Planners bound the altitude inside the band anyway; horizontally an
agent blown out of the box keeps the boundary wind.

Public:
    ``WindInterpolant.build(basis, degree=3)``
    ``.function``: CasADi Function wind(pos[3] m, a[r]) -> (2,) m/s = mean + modes a
    ``.table``: CasADi Function table(pos[3] m) -> (2, r + 1), columns [mean, mode 1, ...]
    ``.__call__(points (..., 3), a (r,)) -> (..., 2)`` NumPy convenience (vectorised)
    ``.rollout_function(n, dt)`` / ``.rollout(x0, u, coeffs, dt)``: explicit Euler paths
    ``.derivatives(points (n, 3), ext (n, r + 1), order)``: value, Jacobian and Hessian of the
        wind at n points in one vectorised NumPy pass (the planners' linearisation)

NumPy derivatives. The planners linearise along a whole predicted path at once (the points
are known), so the Jacobian and the curvature of the wind are evaluated here in NumPy,
vectorised over the points, from the same knots and coefficients as the CasADi spline:
nonzero B-splines and their derivatives per axis (de Boor, The NURBS Book A2.3), one gather
of the (k+1)^3 local coefficient blocks, contraction with [1, a] first (so 2 outputs remain,
not 2 (r + 1)), then with the per-axis basis derivatives. At N = 72, r = 10 on 32x32x16 this
is ~0.3 ms for value, Jacobian and Hessian together, against ~0.7 ms (Jacobian) and ~2 ms
(curvature) for the mapped CasADi derivative splines, which also took 0.2 s and 0.7 s to
build. Clamping follows CasADi's fmin/fmax derivative exactly: factor 1 strictly inside, 0
outside, 1/2 on a face (CasADi's subgradient there; an altitude bound at the grid's top or
bottom sits on a face).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.interpolate import BSpline, make_interp_spline

from romexp.rom.basis import ModalBasis


def _fit_axis(coord: np.ndarray, values: np.ndarray, axis: int, degree: int) -> tuple[np.ndarray, np.ndarray]:
    """Knots and B-spline coefficients interpolating ``values`` along ``axis`` at ``coord``.

    The knots are scipy's (``make_interp_spline``, not-a-knot); the coefficients solve the
    small n x n collocation system once for all the other axes' values at the same time
    (``make_interp_spline`` on the full array is ~20x slower for 10^5 right-hand sides).
    """
    k = int(min(degree, coord.size - 1))
    t = np.asarray(make_interp_spline(coord, np.zeros(coord.size), k=k).t, float)
    B = BSpline.design_matrix(coord, t, k).toarray()  # (n, n)
    v = np.moveaxis(np.asarray(values, float), axis, 0)
    c = np.linalg.solve(B, v.reshape(coord.size, -1)).reshape(v.shape)
    return t, np.moveaxis(c, 0, axis)


def basis_derivatives(t: np.ndarray, k: int, q: np.ndarray, nder: int) -> tuple[np.ndarray, np.ndarray]:
    """Nonzero B-splines of degree ``k`` on knots ``t`` at points ``q`` (n,) and their derivatives.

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


def fit_bspline(axes: list[np.ndarray], values: np.ndarray,
                degree: int = 3) -> tuple[list[np.ndarray], np.ndarray, list[int]]:
    """Tensor-product interpolating B-spline of ``values`` (n0, n1, n2, m) on ``axes`` (3 arrays).

    Returns knots per axis, coefficients (c0, c1, c2, m) and the degree used per axis
    (``min(degree, n_d - 1)`` so that small axes still work).
    """
    knots, degs = [], []
    c = np.asarray(values, float)
    for d, coord in enumerate(axes):
        coord = np.asarray(coord, float)
        if coord.size < 2 or np.any(np.diff(coord) <= 0):
            raise ValueError(f"grid axis {d} needs >= 2 strictly increasing coordinates")
        t, c = _fit_axis(coord, c, d, degree)
        knots.append(t)
        degs.append(int(min(degree, coord.size - 1)))
    return knots, c, degs


@dataclass(eq=False)
class WindInterpolant:
    """Horizontal wind of a modal basis as smooth CasADi Functions (see module docstring)."""

    function: ca.Function
    table: ca.Function
    lo: np.ndarray
    hi: np.ndarray
    n_modes: int
    degree: tuple[int, ...]
    knots: tuple | None = None         # per axis (x, y, z), scipy/CasADi convention
    coef: np.ndarray | None = None     # (cx, cy, cz, r + 1, 2): [mean, modes] x (u, v)

    @classmethod
    def build(cls, basis: ModalBasis, degree: int = 3, name: str = "wind") -> "WindInterpolant":
        g = basis.grid
        iu, iv = basis.component_index("u"), basis.component_index("v")
        r = basis.n_modes
        # fields (m, nz, ny, nx), m ordered mean_u, mean_v, mode1_u, mode1_v, ...
        fields = [basis.mean[iu], basis.mean[iv]]
        for j in range(r):
            fields += [basis.modes[j, iu], basis.modes[j, iv]]
        arr = np.stack(fields, axis=0)
        vals = np.transpose(arr, (3, 2, 1, 0))  # (nx, ny, nz, m)
        knots, coef, degs = fit_bspline([g.x, g.y, g.z], vals, degree)
        m = arr.shape[0]
        # CasADi: value index fastest, then first spline dim (x), y, z  == C order of (z, y, x, m)
        flat = np.transpose(coef, (2, 1, 0, 3)).ravel()
        bs = ca.Function.bspline(f"{name}_bs", [list(k) for k in knots], flat.tolist(), degs, m, {})
        # wrapped so that SX graphs embed it as one call node (BSpline has no SX expansion)
        q = ca.MX.sym("q", 3)
        spline = ca.Function(f"{name}_spline", [q], [bs(q)], {"never_inline": True})
        lo = np.array([g.x[0], g.y[0], g.z[0]], float)
        hi = np.array([g.x[-1], g.y[-1], g.z[-1]], float)
        pos = ca.SX.sym("pos", 3)
        a = ca.SX.sym("a", r)
        pc = ca.fmin(ca.fmax(pos, ca.DM(lo)), ca.DM(hi))
        tab = ca.reshape(spline(pc), 2, r + 1)
        table = ca.Function(f"{name}_table", [pos], [tab], ["pos"], ["table"])
        w = ca.mtimes(tab, ca.vertcat(1, a))
        function = ca.Function(name, [pos, a], [w], ["pos", "a"], ["wind"])
        return cls(function=function, table=table, lo=lo, hi=hi, n_modes=r, degree=tuple(degs),
                   knots=tuple(np.asarray(k, float) for k in knots),
                   coef=np.ascontiguousarray(coef.reshape(coef.shape[:3] + (r + 1, 2))))

    @property
    def _coef_t(self) -> np.ndarray:
        """Coefficients as rows (cx cy cz, 2, r + 1) for the NumPy evaluation (cached)."""
        ct = self.__dict__.get("_coef_t_cache")
        if ct is None:
            c = self.coef
            ct = np.ascontiguousarray(c.reshape(-1, c.shape[3], 2).transpose(0, 2, 1))
            self.__dict__["_coef_t_cache"] = ct
        return ct

    def derivatives(self, points: np.ndarray, ext: np.ndarray, order: int = 2):
        """Wind, its Jacobian and Hessian w.r.t. position at n points, vectorised (NumPy).

        ``points`` (n, 3) m; ``ext`` (n, r + 1) the weights [1, a_1..a_r] of each point (a per
        point: the stages of a horizon have their own forecast). Returns ``(v, J, H)`` with
        v (n, 2) m/s, J (n, 2, 3) 1/s (d/dx, d/dy, d/dz), H (n, 2, 3, 3) 1/(m s) (None when
        ``order`` < 2; J None when ``order`` < 1), clamped to the box as the CasADi function
        (module docstring). Agrees with the CasADi spline to round-off (tests).
        """
        P = np.atleast_2d(np.asarray(points, float))
        E = np.atleast_2d(np.asarray(ext, float))
        n = P.shape[0]
        Pc = np.minimum(np.maximum(P, self.lo), self.hi)
        # CasADi's derivative of fmin(fmax(p, lo), hi): 1 inside, 1/2 on a face, 0 outside
        fac = np.where((P > self.lo) & (P < self.hi), 1.0, np.where((P == self.lo) | (P == self.hi), 0.5, 0.0))
        so = self._native()
        if so is not None and max(self.degree) <= 3 and order <= 2:
            v = np.empty((n, 2))
            J = np.empty((n, 2, 3)) if order >= 1 else np.empty(1)
            H = np.empty((n, 2, 3, 3)) if order >= 2 else np.empty(1)
            tx, ty, tz = self.knots
            cx, cy, cz = self.coef.shape[:3]
            from romexp._native import ptr

            Pc, fac, E = (np.ascontiguousarray(x, dtype=float) for x in (Pc, fac, E))
            const = self.__dict__.get("_native_const")  # addresses of the knots and coefficients
            if const is None or const[0] is not self.coef:
                const = (self.coef, ptr(tx), ptr(ty), ptr(tz), ptr(self.coef))
                self.__dict__["_native_const"] = const
            _, ptx, pty, ptz, pcoef = const
            so.bspline_wind(n, ptr(Pc), ptr(fac), ptr(E), self.n_modes + 1, ptx, tx.size, self.degree[0],
                            pty, ty.size, self.degree[1], ptz, tz.size, self.degree[2], pcoef, cy, cz,
                            int(order), ptr(v), ptr(J), ptr(H))
            return v, (J if order >= 1 else None), (H if order >= 2 else None)
        return self._derivatives_numpy(Pc, fac, E, order)

    def _native(self):
        if self.__dict__.get("_native_off"):
            return None
        from romexp import _native

        return _native.lib()

    def _derivatives_numpy(self, Pc: np.ndarray, fac: np.ndarray, E: np.ndarray, order: int):
        """The NumPy path of ``derivatives`` (and its reference in the tests)."""
        n = Pc.shape[0]
        cx, cy, cz = self.coef.shape[:3]
        firsts, bases = [], []
        for d in range(3):
            f, B = basis_derivatives(self.knots[d], self.degree[d], Pc[:, d], order)
            firsts.append(f)
            bases.append(B)
        kx, ky, kz = (k + 1 for k in self.degree)
        o = order + 1
        # gather order (z, x, y) so that every contraction below is a batched matmul
        iz = firsts[2][:, None] + np.arange(kz)
        ix = firsts[0][:, None] + np.arange(kx)
        iy = firsts[1][:, None] + np.arange(ky)
        flat = ((ix[:, None, :, None] * cy + iy[:, None, None, :]) * cz + iz[:, :, None, None]).reshape(-1)
        blocks = self._coef_t[flat].reshape(n, kz * kx * ky * 2, self.n_modes + 1)   # rows (z, x, y, d)
        loc = np.matmul(blocks, E[:, :, None]).reshape(n, kz, kx, ky, 2)
        loc = loc.transpose(0, 1, 2, 4, 3).reshape(n, kz, kx * 2 * ky)                # (n, z, [x, d, y])
        Bx, By, Bz = (np.ascontiguousarray(B.transpose(1, 0, 2)) for B in bases)   # (n, o, k + 1)
        T = np.matmul(Bz, loc).reshape(n, o * kx * 2, ky)                           # (n, [z, x, d], y)
        T = np.matmul(T, By.transpose(0, 2, 1)).reshape(n, o, kx, 2 * o)             # (n, z, x, [d, y])
        T = np.matmul(Bx, T.transpose(0, 2, 1, 3).reshape(n, kx, o * 2 * o))         # (n, x, [z, d, y])
        T = T.reshape(n, o, o, 2, o).transpose(1, 4, 2, 0, 3)                         # (x, y, z, n, d)
        v = T[0, 0, 0]
        if order < 1:
            return v, None, None
        J = np.stack([T[1, 0, 0], T[0, 1, 0], T[0, 0, 1]], axis=-1) * fac[:, None, :]
        if order < 2:
            return v, J, None
        H = np.empty((n, 2, 3, 3))
        idx = {(0, 0): (2, 0, 0), (1, 1): (0, 2, 0), (2, 2): (0, 0, 2), (0, 1): (1, 1, 0), (0, 2): (1, 0, 1),
               (1, 2): (0, 1, 1)}
        for (i, j), o in idx.items():
            h = T[o] * (fac[:, i] * fac[:, j])[:, None]
            H[:, :, i, j] = h
            H[:, :, j, i] = h
        return v, J, H

    def __call__(self, points: np.ndarray, a: np.ndarray) -> np.ndarray:
        """NumPy evaluation: wind (..., 2) m/s at positions (..., 3) for coefficients a (r,)."""
        p = np.asarray(points, float)
        flat = p.reshape(-1, 3)
        a = np.asarray(a, float).reshape(-1)
        out = self.function.map(flat.shape[0])(flat.T, np.repeat(a[:, None], flat.shape[0], axis=1))
        return np.asarray(out, float).T.reshape(*p.shape[:-1], 2)

    def rollout_function(self, n_steps: int, dt: float) -> ca.Function:
        """CasADi Function (x0[3] m, U[1 x n] m/s, A[r x n]) -> X[3 x n] (positions x_1..x_n, m).

        Explicit Euler of the agent model x+ = x + dt [v_pred(x, a_i), u_i] (paper eq. discrete).
        """
        x = ca.SX.sym("x", 3)
        u = ca.SX.sym("u")
        a = ca.SX.sym("a", self.n_modes)
        step = ca.Function("euler_step", [x, u, a], [x + dt * ca.vertcat(self.function(x, a), u)])
        return step.mapaccum("euler_rollout", int(n_steps))

    def rollout(self, x0: np.ndarray, u: np.ndarray, coeffs: np.ndarray, dt: float) -> np.ndarray:
        """NumPy convenience: positions (n + 1, 3) from x0 under inputs u (n,) and coeffs (>= n, r)."""
        u = np.asarray(u, float).reshape(-1)
        n = u.size
        A = np.asarray(coeffs, float)[:n].T
        X = np.asarray(self.rollout_function(n, dt)(np.asarray(x0, float), u[None, :], A))
        return np.vstack([np.asarray(x0, float).reshape(1, 3), X.T])
