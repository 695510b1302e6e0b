"""A global altitude planner without value interpolation: forward dynamic programming over the
reachable states (``planner=dp_forward``).

Why beside ``planner=dp`` (``romexp.planners.dp``, backward value iteration): a semi-Lagrangian
backward sweep interpolates V_{i+1} at every step; at 10-min steps a 10 m/s wind moves a state
6 km, an eighth of a 50-km cell of the strato grid, and linear interpolation at that fraction
smears V by sqrt(N a (1 - a) / 2) cells, ~100 km over a 12-h horizon, twice the station
radius. In the true wind that DP lost to the local SQP (TWR50 0.41 vs 0.48 on the strato test
episodes). Here no value is ever interpolated: paths are integrated exactly from the current
state and merged by cell.

Agent model (the MPC's and ``planner=dp``'s, explicit Euler at the sampling step dt):
    x_{i+1} = x_i + dt [v_i(x_i, z_i), 0],   z_{i+1} = clip(z_i + dt u_i, z_min, z_max)
with v_i the predicted wind of step i read trilinearly from its values at nodes (the basis
grid's x and y nodes, ``refine`` times finer, and ``n_alt`` levels over the band; the values at
the nodes are the planners' cubic B-spline of the basis, ``romexp.planners.wind``).
Commands: the horizon is cut into stages of ``stage_min`` minutes; in a stage the command is one
fraction f of the actuator's limit at the current altitude, u_i = f u_hi(z_i) (f > 0) or
-f u_lo(z_i) (f < 0), re-evaluated at every step (so a rate table is respected all along); the
fractions are ``romexp.sim.actuator``'s: a discrete actuator's {down, stay, up} = {-1, 0, 1}, a
continuous one's ``n_commands`` fractions evenly spaced in [-1, 1], 0 included. Cost:
``romexp.planners.costs.StationCost`` (quadratic, or ``twr`` with the exact indicator),
    J = sum_{i=0}^{N} q_i l(x_h,i) + sum_i e(u_i),   e(u) = (w_u / N) (u / u_max)^2,
with u the applied speed (z_{i+1} - z_i) / dt of a continuous actuator, the command itself of a
discrete one (as the closed loop applies and scores them).

Forward DP (exact dynamic programming on the cells, Bellman's principle with the cost-to-come):
    S_0 = {x_0},   g(x_0) = q_0 l(x_0)
    S_{s+1} = merge { (Phi_c(x), g(x) + G_c(x)) : x in S_s, c in commands }
where Phi_c integrates the stage's steps under command c and G_c sums their running cost; merge
keeps, per cell of ``cell_km`` x ``cell_km`` x ``cell_alt_m`` (by default from the actuator), the
state of least cost-to-come (and then at most ``max_states`` states, those of least cost). The
plan is the path to argmin g over S_S (q_N l(x_N) is in g), traced back through the kept parents:
J of the returned path is exactly ``PlanResult.cost``. Merging drops a state only when another in
the same cell came there cheaper, so the search is global up to the cell size; with cell -> 0 and
no cap it is the exhaustive search over the stage commands.

Cost per plan: the wind at the nodes (N x nodes x (r + 1), compiled loops) and, per stage, the
states x commands x steps trilinear reads; ``benchmarks/bench.py --dp`` prints it.
"""

from __future__ import annotations

import time

import numpy as np

from romexp.errors import ConfigError
from romexp.interfaces import PlanningContext, PlanResult
from romexp.kernels._jit import njit
from romexp.planners.baselines import horizon_coeffs
from romexp.planners.checks import check_float, check_int, check_optional_float
from romexp.planners.costs import CostSettings, resolve_cost
from romexp.planners.dp import _locate, _tri, check_dp_parameters, dp_setup, plan_inputs
from romexp.planners.horizon import Horizon
from romexp.planners.wind import WindInterpolant

_KINDS = {"quadratic": 0, "twr": 1}


@njit
def _position_cost(kind, x, y, tx, ty, radius, inv_l, w_shape):
    """l(x_h) of ``romexp.planners.costs.StationCost.position`` (exact indicator for twr)."""
    ex = x - tx
    ey = y - ty
    if kind == 0:
        return (ex * ex + ey * ey) * inv_l * inv_l
    d = np.sqrt(ex * ex + ey * ey)
    if d > radius:
        return 1.0 + w_shape * (d - radius) * inv_l
    return 0.0


@njit
def _bound(zb, lob, hib, z, f):
    """f u_hi(z) (f > 0) or -f u_lo(z) (f < 0): the limits tabulated on zb, linear between."""
    n = zb.size
    if z <= zb[0]:
        lo, hi = lob[0], hib[0]
    elif z >= zb[n - 1]:
        lo, hi = lob[n - 1], hib[n - 1]
    else:
        s = (z - zb[0]) / (zb[n - 1] - zb[0]) * (n - 1)
        j = min(int(s), n - 2)
        w = s - j
        lo = lob[j] * (1.0 - w) + lob[j + 1] * w
        hi = hib[j] * (1.0 - w) + hib[j + 1] * w
    return f * hi if f > 0 else -f * lo


@njit
def _stage(
    X,
    g,
    fr,
    i0,
    k,
    W,
    xs,
    lx,
    ix,
    ys,
    ly,
    iy,
    zs,
    lz,
    iz,
    dt,
    zlo,
    zhi,
    zb,
    lob,
    hib,
    discrete,
    q,
    w_eff,
    u_max,
    kind,
    tx,
    ty,
    radius,
    inv_l,
    w_shape,
    Xn,
    gn,
):
    """Integrate every state of X (n, 3) (cost-to-come g) under every fraction of fr for the k
    steps from step i0; results into Xn (n * nc, 3), gn (n * nc), state-major."""
    n = X.shape[0]
    nc = fr.size
    for p in range(n):
        for c in range(nc):
            x = X[p, 0]
            y = X[p, 1]
            z = X[p, 2]
            cost = g[p]
            for i in range(i0, i0 + k):
                u = _bound(zb, lob, hib, z, fr[c])
                zn = z + dt * u
                zn = min(max(zn, min(z, zlo)), max(z, zhi))  # clipped to the band (from outside it: no further away)
                jx, wx = _locate(xs, lx, ix, x)
                jy, wy = _locate(ys, ly, iy, y)
                kk, wz = _locate(zs, lz, iz, z)
                vx = _tri(W[i, :, :, :, 0], kk, wz, jy, wy, jx, wx)  # the wind, trilinear between nodes
                vy = _tri(W[i, :, :, :, 1], kk, wz, jy, wy, jx, wx)
                applied = u if discrete else (zn - z) / dt
                x = x + dt * vx
                y = y + dt * vy
                z = zn
                cost += w_eff * (applied / u_max) ** 2 + q[i + 1] * _position_cost(
                    kind, x, y, tx, ty, radius, inv_l, w_shape
                )
            r = p * nc + c
            Xn[r, 0] = x
            Xn[r, 1] = y
            Xn[r, 2] = z
            gn[r] = cost


def merge(X: np.ndarray, g: np.ndarray, cell: np.ndarray, origin: np.ndarray, max_states: int) -> np.ndarray:
    """Indices of the states kept: per cell (``cell`` (3,) sizes from ``origin``) the one of least g
    (ties: the first), then at most ``max_states`` of them, least g first."""
    idx = np.floor((X - origin) / cell).astype(np.int64)
    idx -= idx.min(axis=0)
    span = idx.max(axis=0) + 1
    key = (idx[:, 2] * span[1] + idx[:, 1]) * span[0] + idx[:, 0]
    order = np.lexsort((np.arange(g.size), g, key))
    ks = key[order]
    first = np.ones(ks.size, bool)
    first[1:] = ks[1:] != ks[:-1]
    keep = order[first]
    if keep.size > max_states:
        keep = keep[np.argsort(g[keep], kind="stable")[:max_states]]
    return keep


class ForwardDPPlanner(Horizon):
    """Forward dynamic programming over the reachable states, merged by cell (module docstring).

    Parameters shared with ``planner=dp`` (``romexp.planners.dp.DPPlanner``, set up by the same
    ``dp_setup``): ``horizon_h``, ``cost`` (``CostSettings`` or its kind), ``n_alt`` (the wind's node
    levels), ``n_commands`` (fractions of the actuator's limits per stage, odd >= 3), ``refine`` (every
    cell of the basis grid split into ``refine`` for the wind's nodes), ``spline_degree``, ``wind``
    ("forecast" | "truth"); and its own ``stage_min`` (min; a command is held this long, a whole
    number of sampling steps), ``cell_km`` (horizontal merge cell), ``cell_alt_m`` (vertical merge cell;
    null = half the least altitude gap one stage opens between neighbouring commands anywhere in the
    band, so that two commands of one stage never merge by altitude alone), ``max_states`` (cap
    after each merge). It keeps no value function.
    """

    def __init__(
        self,
        horizon_h: float = 12.0,
        cost: CostSettings | str = "quadratic",
        n_alt: int = 25,
        n_commands: int = 5,
        refine: int = 1,
        spline_degree: int = 3,
        wind: str = "forecast",
        stage_min: float = 60.0,
        cell_km: float = 10.0,
        cell_alt_m: float | None = None,
        max_states: int = 50_000,
    ) -> None:
        self.horizon_h, self.n_alt, self.n_commands, self.refine, self.spline_degree, self.wind = check_dp_parameters(
            horizon_h, n_alt, n_commands, refine, spline_degree, wind
        )
        self.cost = resolve_cost(cost)
        self.stage_min = check_float("stage_min", stage_min, 0.0, strict=True)
        self.cell_km = check_float("cell_km", cell_km, 0.0, strict=True)
        self.cell_alt_m = check_optional_float("cell_alt_m", cell_alt_m, 0.0, strict=True)
        self.max_states = check_int("max_states", max_states, 1)

    @property
    def uses_truth(self) -> bool:
        """``wind="truth"``: it plans in the true wind of the test span."""
        return self.wind == "truth"

    @property
    def grid_shape(self) -> tuple[int, int, int]:
        """(n_alt, ny, nx) of the wind's nodes."""
        return self.setup_.grid_shape

    def setup(self, context: PlanningContext, wind: WindInterpolant | None = None) -> None:
        # the wind's nodes: every cell refined (an infinite half-width)
        s = self.setup_ = dp_setup(
            context, self.wind, self.cost, wind, self.spline_degree, self.n_alt, self.refine, float("inf")
        )
        self.context, self.N, self.dt, self.z_min, self.z_max = s.context, s.N, s.dt, s.z_min, s.z_max
        self.actuator, self.target, self.radius, self.cost_ = s.actuator, s.target, s.radius, s.cost
        self.interpolant, self.r, self.q_ = s.interpolant, s.interpolant.n_modes, s.cost.weights
        self.xs_, self.ys_, self.zs_, self.axes_, self.tab_ = s.xs, s.ys, s.zs, s.axes, s.tab
        steps = self.stage_min * 60.0 / self.dt
        if steps < 1.0 - 1e-9 or abs(steps - round(steps)) > 1e-6:
            raise ConfigError(
                f"planner.stage_min={self.stage_min:g}: must be a whole number of sampling steps of "
                f"{self.dt / 60.0:g} min (e.g. {max(1, round(steps)) * self.dt / 60.0:g})"
            )
        k = int(round(steps))
        self.stages_ = [(i, min(k, self.N - i)) for i in range(0, self.N, k)]
        m = 1 if self.actuator.discrete else (self.n_commands - 1) // 2
        self.fractions_ = np.concatenate([-np.arange(m, 0, -1) / m, [0.0], np.arange(1, m + 1) / m])
        self.zb_ = np.linspace(self.z_min, self.z_max, 401)
        lo, hi = self.actuator.bounds(self.zb_)
        self.lob_ = np.ascontiguousarray(np.broadcast_to(lo, self.zb_.shape), float)
        self.hib_ = np.ascontiguousarray(np.broadcast_to(hi, self.zb_.shape), float)
        if self.cell_alt_m is None:  # half the least altitude gap between neighbouring commands over a stage
            step = np.minimum(self.hib_, -self.lob_) / (self.fractions_.size // 2)
            step = step[step > 0]
            dz = 0.5 * float(step.min()) * k * self.dt if step.size else (self.z_max - self.z_min) / (self.n_alt - 1)
        else:
            dz = self.cell_alt_m
        self.cell_ = np.array([self.cell_km * 1e3, self.cell_km * 1e3, dz])
        self.origin_ = np.array([self.target[0], self.target[1], self.z_min]) - 0.5 * self.cell_
        c = self.cost_
        self.cost_args_ = (
            _KINDS[c.kind],
            float(self.target[0]),
            float(self.target[1]),
            c.radius,
            1.0 / c.length_scale,
            c.w_shape,
        )

    def _run_stage(self, X, g, i0, k, W, fractions):
        nc = fractions.size
        Xn = np.empty((X.shape[0] * nc, 3))
        gn = np.empty(X.shape[0] * nc)
        _stage(
            X,
            g,
            fractions,
            i0,
            k,
            W,
            *self.axes_[0],
            *self.axes_[1],
            *self.axes_[2],
            self.dt,
            self.z_min,
            self.z_max,
            self.zb_,
            self.lob_,
            self.hib_,
            bool(self.actuator.discrete),
            self.q_,
            self.cost_.w_u / self.N,
            self.cost_.u_max,
            *self.cost_args_,
            Xn,
            gn,
        )
        return Xn, gn

    def winds(self, coeffs: np.ndarray) -> np.ndarray:
        """The predicted wind at the nodes per step, (N, n_alt, ny, nx, 2) m/s."""
        return self.setup_.winds(horizon_coeffs(coeffs, self.r, self.N))

    def plan(self, x0: np.ndarray, t: float, coeffs: np.ndarray) -> PlanResult:
        t_start = time.perf_counter()
        checked = plan_inputs(self.setup_, x0, t, coeffs, t_start)
        if isinstance(checked, PlanResult):
            return checked
        return self._solve(*checked, t_start)

    def rollout(self, x0: np.ndarray, commands: np.ndarray, W: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """Path x (N + 1, 3), applied speeds u (N,) and cost J of one command (an index into
        ``fractions_``) per stage from x0, by the DP's own arithmetic."""
        x = np.empty((self.N + 1, 3))
        u = np.empty(self.N)
        x[0] = x0
        g = np.array([self.q_[0] * float(self.cost_.position(x0[None, :2])[0])])
        for (i0, k), c in zip(self.stages_, commands, strict=True):
            f = self.fractions_[c : c + 1]
            for i in range(i0, i0 + k):
                Xn, g = self._run_stage(x[i][None], g, i, 1, W, f)
                x[i + 1] = Xn[0]
                u[i] = (
                    _bound(self.zb_, self.lob_, self.hib_, x[i, 2], f[0])
                    if self.actuator.discrete
                    else (x[i + 1, 2] - x[i, 2]) / self.dt
                )
        return x, u, float(g[0])

    def search(self, x0: np.ndarray, W: np.ndarray) -> tuple[np.ndarray, float, int]:
        """The forward DP: the command index per stage of the best path, its cost-to-come at the
        horizon (= J) and the largest number of states kept."""
        X = x0[None].copy()
        g = np.array([self.q_[0] * float(self.cost_.position(x0[None, :2])[0])])
        nc = self.fractions_.size
        parents, cmds, n_states = [], [], 1
        for i0, k in self.stages_:
            Xn, gn = self._run_stage(X, g, i0, k, W, self.fractions_)
            keep = merge(Xn, gn, self.cell_, self.origin_, self.max_states)
            parents.append(keep // nc)
            cmds.append(keep % nc)
            X, g = Xn[keep], gn[keep]
            n_states = max(n_states, keep.size)
        j = int(np.argmin(g))
        best = float(g[j])
        seq = np.empty(len(self.stages_), np.int64)
        for s in range(len(self.stages_) - 1, -1, -1):
            seq[s] = cmds[s][j]
            j = int(parents[s][j])
        return seq, best, n_states

    def _solve(self, x0: np.ndarray, C: np.ndarray, t_start: float) -> PlanResult:
        """The plan from checked inputs (``plan_inputs`` checks them and gives the fallback)."""
        W = self.winds(C)
        seq, best, n_states = self.search(x0, W)
        x, u, J = self.rollout(x0, seq, W)
        return PlanResult(
            u=u,
            x=x,
            success=True,
            solve_time_s=time.perf_counter() - t_start,
            iterations=1,
            cost=J,
            message="ok",
            info={
                "value": best,
                "final_distance_km": float(np.hypot(*(x[-1, :2] - self.target)) / 1e3),
                "states": int(n_states),
                "grid": self.grid_shape,
            },
        )
