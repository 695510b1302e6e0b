"""SQP and RTI altitude planners (romexp.planners.mpc) on hand-made two-layer winds."""

from __future__ import annotations

import numpy as np
import pytest

from romexp.data.grid import Grid
from romexp.interfaces import PlanningContext, Planner, PlanResult
from romexp.planners.mpc import RTIPlanner, SQPPlanner
from romexp.rom.basis import ModalBasis

DT = 600.0
N = 12
Z_MID, Z_SCALE, SPEED = 22.5e3, 2.0e3, 10.0
Z_MIN, Z_MAX, U_MAX = 16e3, 29e3, 1.0


def layer_u(z):
    """Eastward above Z_MID, westward below, smoothly switched."""
    return SPEED * np.tanh((np.asarray(z) - Z_MID) / Z_SCALE)


def two_layer_basis(in_mode: bool = False) -> ModalBasis:
    g = Grid(x=np.linspace(-5e5, 5e5, 9), y=np.linspace(-5e5, 5e5, 9), z=np.linspace(15e3, 30e3, 9))
    Z, Y, X = np.meshgrid(g.z, g.y, g.x, indexing="ij")
    zero = np.zeros_like(Z)
    layer = layer_u(Z)
    small = 0.5 * np.sin(X / 3e5) * np.cos(Y / 4e5)  # something non-trivial in v
    if in_mode:
        mean = np.stack([zero, small])
        modes = np.stack([np.stack([layer, zero]), np.stack([zero, np.cos(Z / 5e3)])])
    else:
        mean = np.stack([layer, small])
        modes = np.stack([np.stack([zero + 0.2 * np.cos(Y / 3e5), zero]), np.stack([zero, np.cos(Z / 5e3)])])
    return ModalBasis(g, ("u", "v"), np.ones(2), mean, modes, np.ones(2))


def context(basis, target_x=2e5, n=N):
    return PlanningContext(basis=basis, dt=DT, n_steps=n, target=np.array([target_x, 0.0]), z_min=Z_MIN,
                           z_max=Z_MAX, u_max=U_MAX, radius=5e4)


def make(cls=SQPPlanner, basis=None, target_x=2e5, n=N, **kw):
    p = cls(horizon_h=n * DT / 3600.0, **kw)
    p.setup(context(basis if basis is not None else two_layer_basis(), target_x, n))
    return p


def coeffs(a0=0.0, a1=0.0, n=N):
    return np.tile([a0, a1], (n + 1, 1)).astype(float)


def check_bounds(res: PlanResult, n=N):
    assert res.u.shape == (n,) and res.x.shape == (n + 1, 3)
    assert np.all(np.abs(res.u) <= U_MAX + 1e-9)
    assert np.all(res.x[1:, 2] >= Z_MIN - 1e-6) and np.all(res.x[1:, 2] <= Z_MAX + 1e-6)


def numpy_euler(planner, x0, u, C):
    """Independent rollout: NumPy loop over the interpolant, in metres."""
    x = [np.asarray(x0, float)]
    for i in range(u.size):
        v = planner.wind(x[-1][None], C[i])[0]
        x.append(x[-1] + DT * np.array([v[0], v[1], u[i]]))
    return np.array(x)


def test_protocol_and_config_defaults():
    p = SQPPlanner()
    assert isinstance(p, Planner) and p.horizon_h == 6.0
    assert isinstance(RTIPlanner(), Planner)


@pytest.mark.parametrize("target_x, climbs", [(2e5, True), (-2e5, False)])
def test_sqp_picks_the_layer_that_carries_it_to_the_target(target_x, climbs):
    p = make(target_x=target_x)
    x0 = np.array([0.0, 0.0, 21.5e3])  # slightly in the westward layer
    res = p.plan(x0, 0.0, coeffs())
    assert res.success, res.message
    check_bounds(res)
    if climbs:
        assert res.u[0] > 0.5 and res.x[-1, 2] > Z_MID + 2e3 and res.x[-1, 0] > 2e4
    else:
        assert res.u[0] < -0.5 and res.x[-1, 2] < Z_MID - 2e3 and res.x[-1, 0] < -2e4
    # predicted path == independent Euler rollout of its own u (same interpolant) ...
    np.testing.assert_allclose(res.x, numpy_euler(p, x0, res.u, coeffs()), rtol=0, atol=1e-3)
    # ... and close to the rollout with the analytic wind (interpolation error only)
    x = x0.copy()
    for i in range(N):
        x = x + DT * np.array([layer_u(x[2]), 0.0, res.u[i]])
    assert abs(x[0] - res.x[-1, 0]) < 3e3 and abs(x[2] - res.x[-1, 2]) < 1e-6


def test_bounds_hold_when_the_good_layer_is_at_the_ceiling():
    p = make(target_x=4e5)
    res = p.plan(np.array([0.0, 0.0, 28.5e3]), 0.0, coeffs())
    assert res.success
    check_bounds(res)
    assert np.max(res.x[:, 2]) == pytest.approx(Z_MAX, abs=1.0)  # it rides the ceiling


def test_modes_part_flips_the_plan_with_the_coefficient_sign():
    p = make(basis=two_layer_basis(in_mode=True))
    x0 = np.array([0.0, 0.0, 22.0e3])
    up = p.plan(x0, 0.0, coeffs(+1.0))
    p.reset()
    down = p.plan(x0, 0.0, coeffs(-1.0))
    assert up.success and down.success
    assert up.u[0] > 0.5 and up.x[-1, 2] > Z_MID + 2e3 and up.x[-1, 0] > 2e4
    assert down.u[0] < -0.5 and down.x[-1, 2] < Z_MID - 2e3 and down.x[-1, 0] > 2e4
    np.testing.assert_allclose(down.x, numpy_euler(p, x0, down.u, coeffs(-1.0)), atol=1e-3)


def test_time_varying_forecast_rows_are_used_in_order():
    """The layer structure flips half-way through the horizon: the plan anticipates it."""
    p = make(basis=two_layer_basis(in_mode=True), n=N, target_x=3e5)
    x0 = np.array([0.0, 0.0, 22.5e3])
    for first in (+1.0, -1.0):
        C = coeffs(first)
        C[N // 2:, 0] = -first
        p.reset()
        res = p.plan(x0, 0.0, C)
        assert res.success
        assert first * res.u[0] > 0.5 and np.min(first * res.u) < -0.5
        np.testing.assert_allclose(res.x, numpy_euler(p, x0, res.u, C), atol=1e-3)


def test_gradient_and_exact_hessian_match_finite_differences():
    p = make(basis=two_layer_basis(in_mode=True), n=8)
    rng = np.random.default_rng(3)
    x0n = np.array([0.3, -0.2, 0.45])
    A = rng.uniform(-1, 1, (2, 8))
    u = rng.uniform(-0.5, 0.5, 8)
    X, f = p._rollout(x0n, u, A)
    grad, _ = p._qp_data(X, u, A, "gauss-newton")
    h = 1e-6
    fd = np.array([(p._rollout(x0n, u + h * e, A)[1] - p._rollout(x0n, u - h * e, A)[1]) / (2 * h) for e in np.eye(8)])
    np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-8)
    # exact Hessian (before clipping) by central differences of the gradient
    p2 = make(basis=two_layer_basis(in_mode=True), n=8)
    Hfd = np.array([(p2._qp_data(*_roll(p2, x0n, u + h * e, A), A, "gauss-newton")[0]
                     - p2._qp_data(*_roll(p2, x0n, u - h * e, A), A, "gauss-newton")[0]) / (2 * h) for e in np.eye(8)])
    _, H = p2._qp_data(X, u, A, "exact")
    w = np.linalg.eigvalsh(0.5 * (Hfd + Hfd.T))
    if w.min() > 1e-6:  # convex here: clipping is inactive, so they must agree
        np.testing.assert_allclose(H, 0.5 * (Hfd + Hfd.T), rtol=1e-4, atol=1e-6)
    else:
        assert np.all(np.linalg.eigvalsh(H) > 0)


def _roll(p, x0n, u, A):
    X, _ = p._rollout(x0n, u, A)
    return X, u


def test_warm_start_needs_fewer_iterations_than_cold():
    tight = dict(n_starts=0, tol=1e-7, tol_cost=1e-12)
    basis = two_layer_basis(in_mode=True)
    t = np.arange(N + 2) * DT
    C = np.column_stack([0.8 * np.cos(t / 2e4), 0.5 + 0.5 * np.sin(t / 1e4)])  # a drifting forecast
    p = make(basis=basis, **tight)
    first = p.plan(np.array([0.0, 0.0, 25.0e3]), 0.0, C[:N + 1])
    assert first.success
    # the next sampling instant: the agent moved along the plan, the forecast moved on one step
    x1 = first.x[1]
    warm = p.plan(x1, DT, C[1:])
    cold = make(basis=basis, **tight).plan(x1, DT, C[1:])  # same problem, no previous plan
    assert warm.success and cold.success
    assert warm.info["iterations_per_start"] == {"warm": warm.iterations}
    assert warm.iterations < cold.info["iterations_per_start"]["hold"] - 1
    assert warm.cost == pytest.approx(cold.cost, rel=1e-6)


def test_multistart_keeps_the_best_start_and_counts():
    p = make(n_starts=3, multistart_every=1)
    res = p.plan(np.array([0.0, 0.0, 18e3]), 0.0, coeffs())
    costs = res.info["cost_per_start"]
    assert set(costs) == {"hold", "climb", "descend"}
    assert res.cost == pytest.approx(min(costs.values()))
    res2 = p.plan(res.x[1], DT, coeffs())
    assert "warm" in res2.info["cost_per_start"]
    assert p.stats["plans"] == 2 and p.stats["multistart_runs"] == 1


@pytest.mark.parametrize("cls", [SQPPlanner, RTIPlanner])
def test_failure_returns_success_false_without_raising(cls):
    p = make(cls)
    ok = p.plan(np.array([0.0, 0.0, 21e3]), 0.0, coeffs())
    assert ok.success
    bad = coeffs()
    bad[3, 0] = np.nan
    res = p.plan(ok.x[1], DT, bad)
    assert not res.success and res.message
    assert np.all(np.isfinite(res.u)) and np.all(np.isfinite(res.x)) and res.x.shape == (N + 1, 3)
    np.testing.assert_allclose(res.u[:-1], ok.u[1:], atol=1e-9)  # the shifted previous plan
    wrong = p.plan(ok.x[1], DT, np.zeros((N + 1, 5)))  # wrong number of modes
    assert not wrong.success and np.all(np.isfinite(wrong.u))
    again = p.plan(ok.x[1], DT, coeffs())  # and it recovers
    assert again.success


def test_start_outside_the_band_is_handled():
    p = make()
    res = p.plan(np.array([0.0, 0.0, Z_MAX + 300.0]), 0.0, coeffs())
    assert res.success
    assert np.all(np.abs(res.u) <= U_MAX + 1e-9)
    assert np.all(res.x[2:, 2] <= Z_MAX + 1e-6)


def test_rti_follows_the_right_layer_in_a_nominal_closed_loop():
    p = make(RTIPlanner, target_x=3e5)
    x = np.array([0.0, 0.0, 21.0e3])
    its = []
    for k in range(6):
        res = p.plan(x, k * DT, coeffs())
        assert res.success, res.message
        check_bounds(res)
        its.append(res.iterations)
        x = res.x[1]
    assert its[0] > 1 and all(i == 1 for i in its[1:])
    assert x[2] > 21.0e3 + 5 * DT * 0.9 * U_MAX  # kept climbing at (almost) full rate
    sqp = make(target_x=3e5).plan(x, 0.0, coeffs())
    assert res.cost == pytest.approx(sqp.cost, rel=0.05)  # RTI tracks the converged solution
