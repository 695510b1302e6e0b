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
separable) with scipy's not-a-knot knots and one small collocation solve per axis;
``casadi.interpolant('bspline')`` solves the same problem as one big sparse system, far slower
(benchmarks/results/timings.md). The value layout CasADi expects (output index fastest,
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
        wind at n points in one call of the compiled kernel (the planners' linearisation)

Derivatives. The planners linearise along a whole predicted path at once (the points are
known), so value, Jacobian and Hessian of the wind at the N stages come from one call of the
compiled kernel ``romexp.kernels.bspline.bspline_wind`` (numba: de Boor's basis derivatives
per axis, The NURBS Book A2.3, on the same knots and coefficients as the CasADi spline), several
times faster than the mapped CasADi derivative splines (benchmarks/results/timings.md).
Clamping follows CasADi's fmin/fmax derivative exactly: factor 1 strictly inside, 0 outside,
1/2 on a face (CasADi's subgradient there; an altitude bound at the grid's top or bottom sits on
a face). Why the CasADi spline stays beside the kernel: the planners'
rollouts and the reference solvers are CasADi graphs (``function``, ``rollout_function``),
which need a symbolic node; the kernel is the numeric evaluation the SQP/RTI iterations use,
tested against that node to round-off.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.interpolate import BSpline, make_interp_spline

from romexp.kernels.bspline import bspline_wind
from romexp.rom.basis import ModalBasis


def _fit_axis(coord: np.ndarray, values: np.ndarray, axis: int, degree: int) -> tuple[np.ndarray, np.ndarray]:
    """Knots and B-spline coefficients interpolating ``values`` along ``axis`` at ``coord``.

    The knots are scipy's (``make_interp_spline``, not-a-knot); the coefficients solve the
    small n x n collocation system once for all the other axes' values at the same time
    (``make_interp_spline`` on the full array is much slower for 10^5 right-hand sides).
    """
    k = int(min(degree, coord.size - 1))
    t = np.asarray(make_interp_spline(coord, np.zeros(coord.size), k=k).t, float)
    B = BSpline.design_matrix(coord, t, k).toarray()  # (n, n)
    v = np.moveaxis(np.asarray(values, float), axis, 0)
    c = np.linalg.solve(B, v.reshape(coord.size, -1)).reshape(v.shape)
    return t, np.moveaxis(c, 0, axis)


def fit_bspline(
    axes: list[np.ndarray], values: np.ndarray, degree: int = 3
) -> tuple[list[np.ndarray], np.ndarray, list[int]]:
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


_BUILT: OrderedDict[str, WindInterpolant] = OrderedDict()
_BUILT_MAX = 4


def _basis_key(basis: ModalBasis, degree: int, name: str) -> str:
    """SHA-256 of what ``WindInterpolant.build`` reads of a basis, with its arguments."""
    g = basis.grid  # the spline reads the coordinates only, not the quadrature weights
    h = hashlib.sha256(repr((int(degree), str(name), tuple(basis.components))).encode())
    for a in (basis.mean, basis.modes, g.x, g.y, g.z):
        arr = np.ascontiguousarray(a, dtype=np.float64)
        h.update(repr(arr.shape).encode())
        h.update(arr.tobytes())
    return h.hexdigest()


@dataclass(eq=False)
class WindInterpolant:
    """Horizontal wind of a modal basis as smooth CasADi Functions (see module docstring)."""

    function: ca.Function
    table: ca.Function
    lo: np.ndarray
    hi: np.ndarray
    n_modes: int
    degree: tuple[int, ...]
    knots: tuple | None = None  # per axis (x, y, z), scipy/CasADi convention
    coef: np.ndarray | None = None  # (cx, cy, cz, r + 1, 2): [mean, modes] x (u, v)

    @classmethod
    def build(cls, basis: ModalBasis, degree: int = 3, name: str = "wind") -> WindInterpolant:
        """The interpolant of ``basis`` (module docstring). A process keeps the last few it built,
        by the content of the basis (mean, modes, grid, components) and ``degree``, ``name``: a
        sweep's jobs that load the same fitted model (the fit cache) share one, built once."""
        key = _basis_key(basis, degree, name)
        if key in _BUILT:
            _BUILT.move_to_end(key)
            return _BUILT[key]
        out = cls._build(basis, degree, name)
        _BUILT[key] = out
        while len(_BUILT) > _BUILT_MAX:
            _BUILT.popitem(last=False)
        return out

    @classmethod
    def _build(cls, basis: ModalBasis, degree: int, name: str) -> WindInterpolant:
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
        return cls(
            function=function,
            table=table,
            lo=lo,
            hi=hi,
            n_modes=r,
            degree=tuple(int(d) for d in degs),
            knots=tuple(np.ascontiguousarray(k, dtype=np.float64) for k in knots),
            coef=np.ascontiguousarray(coef.reshape(coef.shape[:3] + (r + 1, 2))),
        )

    def derivatives(self, points: np.ndarray, ext: np.ndarray, order: int = 2):
        """Wind, its Jacobian and Hessian w.r.t. position at n points (``kernels.bspline_wind``).

        ``points`` (n, 3) m; ``ext`` (n, r + 1) the weights [1, a_1..a_r] of each point (a per
        point: the stages of a horizon have their own forecast). Returns ``(v, J, H)`` with
        v (n, 2) m/s, J (n, 2, 3) 1/s (d/dx, d/dy, d/dz), H (n, 2, 3, 3) 1/(m s) (None when
        ``order`` < 2; J None when ``order`` < 1), clamped to the box as the CasADi function
        (module docstring). Agrees with the CasADi spline to round-off (tests).
        """
        if order not in (0, 1, 2):
            raise ValueError(f"WindInterpolant.derivatives: order must be 0, 1 or 2, got {order!r}")
        P = np.ascontiguousarray(np.atleast_2d(np.asarray(points, dtype=np.float64)))
        E = np.ascontiguousarray(np.atleast_2d(np.asarray(ext, dtype=np.float64)))
        if P.shape[1] != 3 or E.shape != (P.shape[0], self.n_modes + 1):
            raise ValueError(
                f"WindInterpolant.derivatives: points must be (n, 3) and ext (n, {self.n_modes + 1}), "
                f"got {P.shape} and {E.shape}"
            )
        if self.knots is None or self.coef is None:
            raise ValueError("WindInterpolant.derivatives: no spline tables (knots, coef); use WindInterpolant.build")
        (tx, ty, tz), (kx, ky, kz) = self.knots, self.degree
        v, J, H = bspline_wind(P, self.lo, self.hi, E, tx, kx, ty, ky, tz, kz, self.coef, int(order))
        return v, (J if order >= 1 else None), (H if order >= 2 else None)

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
