"""One sampling instant of the navigator, shared by the closed loop (``romexp.sim.loop``) and the
agent API (``romexp.agent``): the estimator's observation, ``decide`` (estimate, compose the
horizon's coefficients, plan, fall back, apply the actuator), the planning context and the point
look-ups of fields and of the basis at one position (scalar trilinear stencils, the same numbers as
``romexp.data.interp.TrilinearWeights``). The horizon's step count is the planner's
(``romexp.planners.horizon.planner_steps``).
"""

from __future__ import annotations

import time
from bisect import bisect_right
from dataclasses import dataclass

import numpy as np

from romexp import interrupts
from romexp.data.interp import corners
from romexp.interfaces import Estimator, FlowModel, Observation, Planner, PlanningContext, PlanResult
from romexp.kernels import jit_clock


def fallback_inputs(prev: PlanResult | None, n: int) -> np.ndarray:
    """The previous plan shifted by one step (its last input repeated), else u = 0."""
    if prev is not None and prev.u.size > 1 and np.all(np.isfinite(prev.u)):
        return np.concatenate([prev.u[1:], prev.u[-1:]])[:n]
    return np.zeros(n)


# -- one sampling instant of the navigator (shared with ``romexp.agent``) ------------------------
def observation(
    t: float,
    positions: np.ndarray,
    y: np.ndarray,
    ybar: np.ndarray,
    C: np.ndarray,
    noise_std: float,
    truth_coeffs: np.ndarray | None = None,
) -> Observation:
    """The estimator's observation y - ybar = C a + noise from measurements ``y`` (2p,) (m/s; the
    forecast already subtracted for an anchored model) and the basis rows ``ybar`` (2p,), ``C`` (2p, r)."""
    return Observation(t=t, positions=positions, y=y - ybar, C=C, noise_std=noise_std, truth_coeffs=truth_coeffs)


def compose_coeffs(model: FlowModel, pbasis, a_hat: np.ndarray, t: float, dt: float, n: int) -> np.ndarray:
    """(n + 1, r') planner coefficients at t + i dt: the model's forecast of ``a_hat``, behind the
    forecast coefficients of the planning basis ``pbasis`` (anchored model) when there is one."""
    coeffs = model.forecast(a_hat, dt, n)
    return coeffs if pbasis is None else pbasis.coeffs(t, dt, coeffs)


@dataclass
class Decision:
    """What the navigator decided at one sampling instant."""

    a_hat: np.ndarray  # (r,) estimated coefficients
    plan: PlanResult  # the plan kept (the fallback's when the planner failed)
    ok: bool  # the planner succeeded with finite inputs
    solve_time: float  # s
    u: float  # m/s, the applied speed actuator.apply(plan.u[0], z)


def decide(
    model: FlowModel,
    estimator: Estimator,
    planner: Planner,
    actuator,
    pbasis,
    obs: Observation,
    x: np.ndarray,
    t: float,
    dt: float,
    n: int,
    prev: PlanResult | None,
) -> Decision:
    """Steps 2-5 of the loop (module docstring): estimate (``obs``; r = 0: no estimation),
    compose the coefficients over the horizon, plan, fall back on failure, apply the actuator."""
    r = model.basis_.n_modes
    a_hat = estimator.step(obs) if r else np.zeros(0)
    if not np.all(np.isfinite(a_hat)):
        a_hat = np.zeros(r)
    coeffs = compose_coeffs(model, pbasis, a_hat, t, dt, n)
    tic, jit0 = time.perf_counter(), jit_clock.seconds()
    try:
        res = planner.plan(x.copy(), t, coeffs)
    except Exception as exc:  # a planner bug must not end a night-long sweep
        interrupts.check(exc)  # ... but a signal a compiled solve turned into an error is the interrupt
        res = PlanResult(
            u=np.full(n, np.nan), x=np.full((n + 1, 3), np.nan), success=False, message=f"{type(exc).__name__}: {exc}"
        )
    interrupts.check()  # a solve that swallowed the signal and failed: not a solver failure
    solve_time = res.solve_time_s or (time.perf_counter() - tic)
    # a kernel's first call compiles it (or loads numba's cache): a one-off cost, the run's
    # jit_compile_s, not this step's planning time (romexp.kernels.jit_clock)
    solve_time = max(solve_time - (jit_clock.seconds() - jit0), 0.0)
    ok = bool(res.success) and res.u.size >= 1 and bool(np.all(np.isfinite(res.u)))
    if not ok:
        res = PlanResult(u=fallback_inputs(prev, n), x=res.x, success=False, message=res.message)
    u = float(actuator.apply(res.u[0], x[2]))
    return Decision(a_hat=a_hat, plan=res, ok=ok, solve_time=solve_time, u=u)


def make_context(
    basis,
    dt: float,
    n_steps: int,
    target,
    z_band: tuple[float, float],
    u_max: float,
    radius: float,
    actuator=None,
    truth=None,
    t0: float = 0.0,
) -> PlanningContext:
    """A planner's context from explicit values (SI: s, m, m/s; ``z_band`` = (z_min, z_max))."""
    return PlanningContext(
        basis=basis,
        dt=float(dt),
        n_steps=int(n_steps),
        target=np.asarray(target, float),
        z_min=float(z_band[0]),
        z_max=float(z_band[1]),
        u_max=float(u_max),
        radius=float(radius),
        truth=truth,
        t0=float(t0),
        actuator=actuator,
    )


def planning_context(
    model: FlowModel, scenario, n_steps: int, truth=None, basis=None, t0: float = 0.0
) -> PlanningContext:
    """What a planner needs from a fitted flow model and a scenario (``basis``: the planning
    basis when it is not the model's, e.g. an anchored model's; ``t0``: the time of step 0, s)."""
    return make_context(
        model.basis_ if basis is None else basis,
        scenario.dt,
        n_steps,
        scenario.target(),
        scenario.altitude_bounds(model.basis_.grid),
        scenario.u_max,
        scenario.radius_km * 1000.0,
        actuator=scenario.actuator,
        truth=truth,
        t0=t0,
    )


def stencil(axes: tuple, p) -> tuple[np.ndarray, np.ndarray]:
    """Trilinear corner indices (8,) into the flattened (z, y, x) grid and weights (8,) of one
    point, in scalar arithmetic: the same numbers and order as ``TrilinearWeights.at``."""
    out = []
    for c, q in zip(axes, (float(p[0]), float(p[1]), float(p[2]))):
        n = len(c)
        q = min(max(q, c[0]), c[-1])
        i = min(max(bisect_right(c, q) - 1, 0), n - 2)
        out.append((i, (q - c[i]) / (c[i + 1] - c[i])))
    (ix, tx), (iy, ty), (iz, tz) = out
    idx, wts = corners(ix, iy, iz, tx, ty, tz, len(axes[1]), len(axes[0]))
    return np.array(idx), np.array(wts)


def grid_axes(grid) -> tuple[list, list, list]:
    """(x, y, z) coordinate lists of a grid, the form ``stencil`` reads."""
    return grid.x.tolist(), grid.y.tolist(), grid.z.tolist()


def field_at_point(axes: tuple, bracket, F: np.ndarray, p, t: float, slot: list) -> np.ndarray:
    """(3,) wind (u, v, w; absent components 0) at one point ``p`` and time ``t`` of fields ``F``
    (T, nc, G) on the flattened grid of ``axes``: trilinear in space, linear in time by
    ``bracket(t) -> (i, j, s)``; component c goes to slot ``slot[c]``."""
    idx, w = stencil(axes, p)
    i, j, s = bracket(t)
    vi = F[i][:, idx] @ w
    v = vi if s == 0.0 else (1 - s) * vi + s * (F[j][:, idx] @ w)
    out = np.zeros(3)
    out[slot] = v
    return out


def basis_table(basis) -> np.ndarray:
    """(G, nc, r + 1) basis values per grid point: [mean, mode 1..r] per component."""
    r, nc = basis.n_modes, len(basis.components)
    E = np.concatenate([basis.mean[None], basis.modes], axis=0).reshape(r + 1, nc, -1)
    return np.ascontiguousarray(E.transpose(2, 1, 0))


def basis_at_point(axes: tuple, table: np.ndarray, p) -> np.ndarray:
    """(nc, r + 1) basis values [mean, modes] at one point (trilinear; ``table`` from ``basis_table``)."""
    idx, w = stencil(axes, p)
    return np.tensordot(w, table[idx], axes=(0, 0))
