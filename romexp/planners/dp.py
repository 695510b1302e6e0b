"""A global altitude planner: dynamic programming on the predicted wind (``planner=dp``).

Agent model (the MPC's, explicit Euler at the sampling step dt):
    x_{i+1} = x_i + dt [v_i(x_i), 0],   z_{i+1} = clip(z_i + dt u_i, z_min, z_max)
with v_i = mean + modes @ coeffs[i] the predicted horizontal wind of step i (the planners'
cubic B-spline of the basis, ``romexp.planners.wind``) and u_i one of the actuator's
commands at z_i (``romexp.sim.actuator``: a discrete actuator's {down, stay, up}; a continuous
one's ``n_commands`` speeds between its altitude-dependent bounds, 0 included).
Cost: ``romexp.planners.costs.StationCost`` (``cost="quadratic"``, the SQP's normalised cost,
or ``"twr"``, the time outside the station radius with the exact indicator),
    J = sum_i q_i l(x_h,i) + sum_i e(u_i),   e(u) = (w_u / N) (u / u_max)^2.

Backward value iteration with semi-Lagrangian transport on a grid of nodes p = (x, y, z):
    V_N(p) = q_N l(p)
    V_i(p) = q_i l(p) + min_c [ e(u_c(z)) + V_{i+1}(p + dt (v_i(p), u_c(z)) with z clipped) ]
V_{i+1} is read trilinearly between the nodes, with positions clamped to the grid box (the
value is continued constantly outside). The grid: horizontally the basis grid's x and y
nodes (``refine`` > 1 splits every cell within ``refine_radius_km`` of the target, default
2 R, into ``refine`` cells), vertically ``n_alt`` levels evenly spaced in [z_min, z_max].
The vertical arrival points depend only on the level and the command, so their interpolation
weights and the effort terms are computed once in ``setup``; the wind at the nodes too (the
(2, r + 1) spline table per node), so a plan is one compiled sweep (numba) over
N x nodes x commands. Forward pass: from x0, at each step the argmin is re-evaluated at the
actual state (commands at the actual altitude, V_{i+1} interpolated at the arrival points,
wind from the spline at the state), so the plan is a path of the Euler model itself; ties go
to the smaller |u|. ``PlanResult.cost`` is J of that path, ``info["value"]`` V_0(x0): they
differ by the interpolation error only.

Limitation (measured on the strato set): at 10-min steps a state moves a small fraction a of a
cell per step, and the linear interpolation of V at that fraction diffuses it by about
sqrt(N a (1 - a) / 2) cells, ~100 km over a 12-h horizon on the 50-km strato grid. In the true
wind this DP held station less than the local SQP (TWR50 0.41 vs 0.48 on the test episodes);
``planner=dp_forward`` (``romexp.planners.dp_forward``) integrates paths exactly from the current
state instead, and is the strato preset's planner.

The index lookups are O(1)
and branch-free (``axis_lut``): a binary search there made the sweep several times slower.
"""

from __future__ import annotations

import dataclasses
import itertools
import time
from typing import Any

import numpy as np

from romexp.interfaces import PlanningContext, PlanResult
from romexp.kernels._jit import njit
from romexp.planners.baselines import horizon_coeffs
from romexp.planners.checks import check_int, check_optional_float
from romexp.planners.costs import CostSettings, StationCost, resolve_cost
from romexp.planners.horizon import Horizon, check_horizon_h
from romexp.planners.truth import TruthWind, check_wind
from romexp.planners.wind import WindInterpolant
from romexp.sim.actuator import Symmetric
from romexp.threads import single_thread_blas


def axis_lut(ax: np.ndarray) -> tuple[np.ndarray, float]:
    """A lookup table for ``_locate``: bins of width <= the smallest spacing of ``ax`` over
    [ax[0], ax[-1]], lut[b] = the index of the node at or below bin b's left edge; and 1/width."""
    ax = np.asarray(ax, float)
    m = int(min(np.ceil((ax[-1] - ax[0]) / np.min(np.diff(ax)) - 1e-9), 1_000_000))
    m = max(m, 1)
    edges = ax[0] + (ax[-1] - ax[0]) * np.arange(m + 1) / m
    lut = np.clip(np.searchsorted(ax, edges, side="right") - 1, 0, ax.size - 2).astype(np.int64)
    return lut, m / (ax[-1] - ax[0])


@njit
def _locate(ax, lut, inv, q):
    """Lower index i and weight t of q in the ascending axis, clamped to [ax[0], ax[-1]] (NaN ->
    the first node). O(1) and branch-free in the interior: a bin of ``axis_lut`` holds at most
    one node, so its table entry is the answer or one below it."""
    n = ax.size
    s = (q - ax[0]) * inv
    if not s > 0.0:
        return 0, 0.0
    if s >= lut.size or q >= ax[n - 1]:
        return n - 2, 1.0
    i = lut[int(s)]
    i += np.int64(ax[i + 1] <= q)
    return i, (q - ax[i]) / (ax[i + 1] - ax[i])


@njit
def _tri(Vn, k, wz, jy, wy, jx, wx):
    a = (Vn[k, jy, jx] * (1.0 - wx) + Vn[k, jy, jx + 1] * wx) * (1.0 - wy) + (
        Vn[k, jy + 1, jx] * (1.0 - wx) + Vn[k, jy + 1, jx + 1] * wx
    ) * wy
    b = (Vn[k + 1, jy, jx] * (1.0 - wx) + Vn[k + 1, jy, jx + 1] * wx) * (1.0 - wy) + (
        Vn[k + 1, jy + 1, jx] * (1.0 - wx) + Vn[k + 1, jy + 1, jx + 1] * wx
    ) * wy
    return a * (1.0 - wz) + b * wz


@njit
def _backward(V, xs, lx, ix, ys, ly, iy, W, dt, lpos, q, kz, tz, eff, klo, khi):
    """Fill V[N-1..0] (V (N + 1, nz, ny, nx), V[N] set) by the recursion of the module docstring.

    xs, ys: the node axes (lx, ix and ly, iy their ``axis_lut``); W (N, nz, ny, nx, 2): the predicted
    wind at the nodes per step; lpos (ny, nx) l at the
    nodes; q (N + 1,); kz, tz (nz, nc) the vertical arrival's lower level and weight per level
    and command; eff (nz, nc) the effort terms; klo, khi (nz,) the range of levels the
    commands of a level touch. Per node the horizontal (bilinear) values of V_{i+1} at the
    arrival are formed once per touched level, then each command is a linear blend of two.
    Commands are ordered by |u| so that the strict < keeps the smallest |u| among ties.
    """
    N = W.shape[0]
    nz, ny, nx = V.shape[1], V.shape[2], V.shape[3]
    nc = kz.shape[1]
    H = np.empty(nz)
    for i in range(N - 1, -1, -1):
        Vn = V[i + 1]
        Wi = W[i]
        for a in range(nz):
            k0 = klo[a]
            k1 = khi[a]
            for b in range(ny):
                for c in range(nx):
                    jx, wx = _locate(xs, lx, ix, xs[c] + dt * Wi[a, b, c, 0])
                    jy, wy = _locate(ys, ly, iy, ys[b] + dt * Wi[a, b, c, 1])
                    for k in range(k0, k1 + 1):
                        H[k] = (Vn[k, jy, jx] * (1.0 - wx) + Vn[k, jy, jx + 1] * wx) * (1.0 - wy) + (
                            Vn[k, jy + 1, jx] * (1.0 - wx) + Vn[k, jy + 1, jx + 1] * wx
                        ) * wy
                    best = np.inf
                    for h in range(nc):
                        k = kz[a, h]
                        t = tz[a, h]
                        val = eff[a, h] + H[k] * (1.0 - t) + H[k + 1] * t
                        if val < best:
                            best = val
                    V[i, a, b, c] = q[i] * lpos[b, c] + best


def wind_at_nodes(ext: np.ndarray, tab: np.ndarray) -> np.ndarray:
    """W (N, 2 G) = ext (N, r + 1) @ tab (r + 1, 2 G): the predicted wind at every node per step, one
    BLAS product on a single thread (``romexp.threads.single_thread_blas``: threaded BLAS on shared
    cores was slower; serial dgemm is faster than the compiled plain loops it replaced)."""
    with single_thread_blas():
        return np.ascontiguousarray(ext) @ tab


@njit
def _interp(Vi, xs, lx, ix, ys, ly, iy, zs, lz, iz, pts):
    """V_i trilinearly at points (n, 3), clamped to the grid box."""
    out = np.empty(pts.shape[0])
    for p in range(pts.shape[0]):
        jx, wx = _locate(xs, lx, ix, pts[p, 0])
        jy, wy = _locate(ys, ly, iy, pts[p, 1])
        k, wz = _locate(zs, lz, iz, pts[p, 2])
        out[p] = _tri(Vi, k, wz, jy, wy, jx, wx)
    return out


def refined_axis(ax: np.ndarray, centre: float, half_width: float, factor: int) -> np.ndarray:
    """``ax`` with every interval whose midpoint is within ``half_width`` of ``centre`` split into
    ``factor`` equal parts."""
    ax = np.asarray(ax, float)
    if factor <= 1:
        return ax.copy()
    out = [ax[:1]]
    for a, b in itertools.pairwise(ax):
        if abs(0.5 * (a + b) - centre) <= half_width:
            out.append(np.linspace(a, b, factor + 1)[1:])
        else:
            out.append(np.array([b]))
    return np.concatenate(out)


@dataclasses.dataclass
class DPSetup:
    """What both dynamic programs (``DPPlanner``, ``romexp.planners.dp_forward.ForwardDPPlanner``) build
    from a planning context: the band, the actuator, the station cost (exact indicator), the wind
    interpolant (on the truth's basis for ``wind="truth"``) and its values on the (x, y, z) nodes."""

    context: PlanningContext
    N: int
    dt: float
    z_min: float
    z_max: float
    actuator: Any
    target: np.ndarray  # (2,) m
    radius: float  # m
    cost: StationCost
    interpolant: WindInterpolant
    truth: TruthWind | None
    xs: np.ndarray  # the node axes (m)
    ys: np.ndarray
    zs: np.ndarray
    axes: tuple  # per axis (nodes, lut, 1 / bin width) for ``_locate``
    tab: np.ndarray  # (r + 1, G * 2): ext_i @ tab is the wind at every node, (u, v) fastest

    @property
    def grid_shape(self) -> tuple[int, int, int]:
        return (self.zs.size, self.ys.size, self.xs.size)

    def winds(self, C: np.ndarray) -> np.ndarray:
        """The wind at the nodes per step, (N, n_alt, ny, nx, 2) m/s, for horizon coefficients C (N, r)."""
        ext = np.column_stack([np.ones(self.N), C])
        return wind_at_nodes(ext, self.tab).reshape((self.N,) + self.grid_shape + (2,))


def dp_setup(
    context: PlanningContext,
    wind_source: str,
    costs: CostSettings,
    interpolant: WindInterpolant | None,
    spline_degree: int,
    n_alt: int,
    refine: int,
    refine_half_width_m: float | None,
) -> DPSetup:
    """The shared set-up of the dynamic programs (``DPSetup``); the nodes: the basis grid's x and y
    (intervals within ``refine_half_width_m`` of the target, default 2 R, split into ``refine``),
    ``n_alt`` levels evenly spaced over the band."""
    context, truth = TruthWind.for_planner(wind_source, context)
    if truth is not None:
        interpolant = None  # the truth's own basis
    N, dt = int(context.n_steps), float(context.dt)
    z_min, z_max = float(context.z_min), float(context.z_max)
    if N < 1 or not z_max > z_min or not float(context.u_max) > 0:
        raise ValueError("need n_steps >= 1, z_max > z_min and u_max > 0")
    target = np.asarray(context.target, float)[:2]
    radius = float(context.radius)
    cost = costs.station_cost(N, target, radius, float(context.u_max))
    if interpolant is None:
        interpolant = WindInterpolant.build(context.basis, degree=spline_degree)
    g = context.basis.grid
    half = refine_half_width_m if refine_half_width_m is not None else 2.0 * radius
    xs = refined_axis(g.x, target[0], half, refine)
    ys = refined_axis(g.y, target[1], half, refine)
    zs = np.linspace(z_min, z_max, n_alt)
    Z, Y, X = np.meshgrid(zs, ys, xs, indexing="ij")
    P = np.stack([X.ravel(), Y.ravel(), Z.ravel()])
    r = interpolant.n_modes
    tab = np.asarray(interpolant.table.map(P.shape[1])(P), float)  # (2, G (r + 1)), node-major blocks
    return DPSetup(
        context=context,
        N=N,
        dt=dt,
        z_min=z_min,
        z_max=z_max,
        actuator=context.actuator if context.actuator is not None else Symmetric(float(context.u_max)),
        target=target,
        radius=radius,
        cost=cost,
        interpolant=interpolant,
        truth=truth,
        xs=xs,
        ys=ys,
        zs=zs,
        axes=tuple((a,) + axis_lut(a) for a in (xs, ys, zs)),
        tab=np.ascontiguousarray(tab.reshape(2, -1, r + 1).transpose(2, 1, 0).reshape(r + 1, -1)),
    )


def plan_inputs(setup: DPSetup, x0, t: float, coeffs, t_start: float) -> tuple[np.ndarray, np.ndarray] | PlanResult:
    """(x0 (3,), horizon coefficients C (N, r)) checked, the true ones for ``wind="truth"``; or the
    fallback plan (u = 0, ``success=False``) when they are not usable."""
    if setup.truth is not None:  # wind="truth": the forecast passed in is ignored
        coeffs = setup.truth.at(t, setup.dt, setup.N)
    x0 = np.asarray(x0, float).reshape(3)
    try:
        C = horizon_coeffs(coeffs, setup.interpolant.n_modes, setup.N)
        if not (np.all(np.isfinite(x0)) and np.all(np.isfinite(C))):
            raise FloatingPointError("non-finite x0 or coeffs")
    except (ValueError, FloatingPointError) as exc:
        return PlanResult(
            u=np.zeros(setup.N),
            x=np.repeat(np.nan_to_num(x0)[None], setup.N + 1, axis=0),
            success=False,
            solve_time_s=time.perf_counter() - t_start,
            message=f"{type(exc).__name__}: {exc}",
            info={"fallback": True},
        )
    return x0, C


def check_dp_parameters(horizon_h, n_alt, n_commands, refine, spline_degree, wind) -> tuple:
    """The parameters both dynamic programs take, checked (``romexp.planners.checks``)."""
    return (
        check_horizon_h(horizon_h),
        check_int("n_alt", n_alt, 2),
        check_int("n_commands", n_commands, 3, odd=True),
        check_int("refine", refine, 1),
        check_int("spline_degree", spline_degree, 1, 3),
        check_wind(wind),
    )


class DPPlanner(Horizon):
    """Dynamic programming over (x, y, z) nodes and the horizon's steps (module docstring).

    Parameters: ``horizon_h`` (h; N comes from the context), ``cost`` (``CostSettings`` or its kind
    "quadratic" | "twr"; w_p counts for quadratic only, w_shape for twr only, the indicator is exact),
    ``n_alt`` vertical levels, ``n_commands`` speeds of a continuous actuator (odd, >= 3; a discrete
    one has its 3 commands), ``refine`` and ``refine_radius_km`` (null = 2 R) of the horizontal grid
    around the target, ``spline_degree`` of the wind interpolant; ``wind``: "forecast" (the
    coefficients passed to ``plan``) or "truth" (the true wind of the test span,
    ``romexp.planners.truth``; the coefficients passed to ``plan`` are ignored).
    """

    def __init__(
        self,
        horizon_h: float = 6.0,
        cost: CostSettings | str = "quadratic",
        n_alt: int = 25,
        n_commands: int = 5,
        refine: int = 1,
        refine_radius_km: float | None = None,
        spline_degree: int = 3,
        wind: str = "forecast",
    ) -> None:
        self.horizon_h, self.n_alt, self.n_commands, self.refine, self.spline_degree, self.wind = check_dp_parameters(
            horizon_h, n_alt, n_commands, refine, spline_degree, wind
        )
        self.cost = resolve_cost(cost)
        self.refine_radius_km = check_optional_float("refine_radius_km", refine_radius_km, 0.0, strict=True)

    @property
    def uses_truth(self) -> bool:
        """``wind="truth"``: it plans in the true wind of the test span."""
        return self.wind == "truth"

    # ------------------------------------------------------------------ setup
    def setup(self, context: PlanningContext, wind: WindInterpolant | None = None) -> None:
        half = None if self.refine_radius_km is None else self.refine_radius_km * 1e3
        s = self.setup_ = dp_setup(
            context, self.wind, self.cost, wind, self.spline_degree, self.n_alt, self.refine, half
        )
        self.context, self.N, self.dt, self.z_min, self.z_max = s.context, s.N, s.dt, s.z_min, s.z_max
        self.actuator, self.target, self.radius, self.cost_ = s.actuator, s.target, s.radius, s.cost
        self.interpolant, self.r, self.q_ = s.interpolant, s.interpolant.n_modes, s.cost.weights
        self.xs_, self.ys_, self.zs_, self.axes_, self.tab_ = s.xs, s.ys, s.zs, s.axes, s.tab
        N, dt = self.N, self.dt
        nz, ny, nx = s.grid_shape
        # commands per level, ordered by |u| (ties -> smaller |u|), arrival levels and effort
        cmds = self.actuator.commands(self.zs_, self.n_commands)
        order = np.argsort(np.abs(cmds), axis=1, kind="stable")
        self.cmds_ = np.take_along_axis(cmds, order, axis=1)
        zn = np.clip(self.zs_[:, None] + dt * self.cmds_, self.z_min, self.z_max)
        za, zl, zi = self.axes_[2]
        loc = [[_locate(za, zl, zi, float(z)) for z in row] for row in zn]
        self.kz_ = np.array([[k for k, _ in row] for row in loc], dtype=np.int64)
        self.tz_ = np.array([[t for _, t in row] for row in loc], dtype=float)
        self.klo_ = np.ascontiguousarray(self.kz_.min(axis=1))
        self.khi_ = np.ascontiguousarray(self.kz_.max(axis=1) + 1)
        applied = self.cmds_ if self.actuator.discrete else (zn - self.zs_[:, None]) / dt
        self.eff_ = np.ascontiguousarray(self.cost_.effort(applied))
        XY = np.stack(np.meshgrid(self.xs_, self.ys_, indexing="xy"), axis=-1)  # (ny, nx, 2)
        self.lpos_ = np.ascontiguousarray(self.cost_.position(XY))
        self.V_ = np.empty((N + 1, nz, ny, nx))

    @property
    def grid_shape(self) -> tuple[int, int, int]:
        """(n_alt, ny, nx) of the DP nodes."""
        return (self.zs_.size, self.ys_.size, self.xs_.size)

    # ------------------------------------------------------------------- plan
    def _coeffs(self, coeffs) -> np.ndarray:
        return horizon_coeffs(coeffs, self.r, self.N)

    def values(self, coeffs: np.ndarray) -> np.ndarray:
        """V_0..V_N (N + 1, n_alt, ny, nx) on the nodes for forecast ``coeffs`` (the backward pass)."""
        W = self.setup_.winds(self._coeffs(coeffs))
        V = self.V_
        V[self.N] = self.q_[self.N] * self.lpos_[None]
        _backward(
            V,
            *self.axes_[0],
            *self.axes_[1],
            W,
            self.dt,
            self.lpos_,
            self.q_,
            self.kz_,
            self.tz_,
            self.eff_,
            self.klo_,
            self.khi_,
        )
        return V

    def value_at(self, i: int, points: np.ndarray) -> np.ndarray:
        """V_i (of the last plan) at positions (n, 3), trilinear, clamped to the grid box."""
        return _interp(
            self.V_[i],
            *self.axes_[0],
            *self.axes_[1],
            *self.axes_[2],
            np.ascontiguousarray(np.atleast_2d(points), float),
        )

    def _next_z(self, z: float, u: np.ndarray) -> np.ndarray:
        """Altitude after one step: clipped to the band (or, from outside it, not moving further away)."""
        return np.clip(z + self.dt * u, min(z, self.z_min), max(z, self.z_max))

    def plan(self, x0: np.ndarray, t: float, coeffs: np.ndarray) -> PlanResult:
        t_start = time.perf_counter()
        checked = plan_inputs(self.setup_, x0, t, coeffs, t_start)
        if isinstance(checked, PlanResult):
            return checked
        return self._solve(*checked, t_start)

    def _solve(self, x0: np.ndarray, C: np.ndarray, t_start: float) -> PlanResult:
        """The plan from checked x0 (3,) and horizon coefficients C (N, r) (``plan_inputs``)."""
        self.values(C)
        ext = np.column_stack([np.ones(self.N), C])
        u = np.empty(self.N)
        x = np.empty((self.N + 1, 3))
        x[0] = x0
        for i in range(self.N):
            v = self.interpolant.derivatives(x[i][None], ext[i][None], order=0)[0][0]
            cmds = self.actuator.commands(x[i, 2], self.n_commands)
            cmds = cmds[np.argsort(np.abs(cmds), kind="stable")]
            zn = self._next_z(x[i, 2], cmds)
            pts = np.empty((cmds.size, 3))
            pts[:, 0] = x[i, 0] + self.dt * v[0]
            pts[:, 1] = x[i, 1] + self.dt * v[1]
            pts[:, 2] = zn
            applied = cmds if self.actuator.discrete else (zn - x[i, 2]) / self.dt
            h = int(np.argmin(self.cost_.effort(applied) + self.value_at(i + 1, pts)))  # first minimum: smaller |u|
            u[i] = applied[h]
            x[i + 1] = pts[h]
        J = self.cost_.total(x, u)
        V0 = float(self.value_at(0, x0[None])[0])
        return PlanResult(
            u=u,
            x=x,
            success=True,
            solve_time_s=time.perf_counter() - t_start,
            iterations=1,
            cost=J,
            message="ok",
            info={
                "value": V0,
                "final_distance_km": float(np.hypot(*(x[-1, :2] - self.target)) / 1e3),
                "grid": self.grid_shape,
            },
        )
