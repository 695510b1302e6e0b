"""SQP and RTI altitude planners (romexp.planners.sqp / rti / base / condensed) on hand-made two-layer winds."""

from __future__ import annotations

import inspect
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

import romexp
from helpers.configs import planner_yaml
from helpers.mpc_case import (
    DT,
    U_MAX,
    Z_MAX,
    Z_MID,
    Z_MIN,
    N,
    coeffs,
    layer_u,
    make,
    two_layer_basis,
)
from romexp.interfaces import Planner, PlanResult
from romexp.planners import CostSettings, RTIPlanner, SQPPlanner
from romexp.planners.base import MPCBase
from romexp.planners.qp.ipm import CumsumIPM

CONF = Path(romexp.__file__).parent / "conf" / "planner"


def check_bounds(res: PlanResult, n=N):
    assert res.u.shape == (n,) and res.x.shape == (n + 1, 3)
    assert np.all(np.abs(res.u) <= U_MAX + 1e-9)
    assert np.all(res.x[1:, 2] >= Z_MIN - 1e-6) and np.all(res.x[1:, 2] <= Z_MAX + 1e-6)


def numpy_euler(planner, x0, u, C):
    """Independent rollout: NumPy loop over the interpolant, in metres."""
    x = [np.asarray(x0, float)]
    for i in range(u.size):
        v = planner.interpolant(x[-1][None], C[i])[0]
        x.append(x[-1] + DT * np.array([v[0], v[1], u[i]]))
    return np.array(x)


def _defaults(cls) -> dict:
    return {k: p.default for k, p in inspect.signature(cls.__init__).parameters.items() if k != "self"}


@pytest.mark.parametrize("name, cls", [("sqp", SQPPlanner), ("rti", RTIPlanner)])
def test_constructor_defaults_are_the_shipped_yaml(name, cls):
    """Every key of romexp/conf/planner/<name>.yaml equals the class default, and every
    parameter is in the yaml (so the yaml documents the whole signature)."""
    cfg = planner_yaml(name)
    assert cfg.pop("_target_").rsplit(".", 1)[-1] == cls.__name__
    qp = cfg.pop("qp")
    cost = cfg.pop("cost")  # planner/cost/quadratic.yaml: the CostSettings defaults
    assert cost.pop("_target_") == "romexp.planners.costs.CostSettings" and CostSettings(**cost) == CostSettings()
    defaults = _defaults(cls)
    assert set(cfg) | {"qp", "cost"} == set(defaults) and defaults["cost"] == "quadratic"
    assert cfg == {k: v for k, v in defaults.items() if k not in ("qp", "cost")}
    # the nested QP component: the default shorthand "ipm" is CumsumIPM with its defaults
    assert defaults["qp"] == "ipm" and qp.pop("_target_") == "romexp.planners.qp.ipm.CumsumIPM"
    assert qp == _defaults(CumsumIPM)
    p = cls()
    assert isinstance(p, Planner) and isinstance(p.qp, CumsumIPM)
    assert (p.qp.tol, p.qp.max_iter) == (qp["tol"], qp["max_iter"])


def test_subclasses_declare_only_their_own_defaults():
    """The shared parameters live once in MPCBase (whose defaults are SQP's); RTI redeclares
    only n_level_starts and adds its own two."""
    base = _defaults(MPCBase)
    sqp, rti = _defaults(SQPPlanner), _defaults(RTIPlanner)
    assert {k: sqp[k] for k in base} == base
    assert {k for k in base if rti[k] != base[k]} == {"n_level_starts"}
    assert set(rti) - set(base) == {"rti_iter", "first_hessian"}
    assert set(sqp) - set(base) == {"multistart_every", "n_screen", "warm_max_iter"}
    own = inspect.get_annotations(RTIPlanner)  # what rti.py declares itself
    assert set(own) == {"n_level_starts", "rti_iter", "first_hessian"}
    with pytest.raises(NotImplementedError):  # the base is not a planner by itself
        MPCBase()._solve(None, None)


@pytest.mark.parametrize(
    "cls, kw, match",
    [
        (SQPPlanner, {"n_starts": 4}, r"n_starts must be an integer in 0\.\.3, got 4"),
        (SQPPlanner, {"n_starts": 1.5}, r"n_starts must be an integer"),
        (SQPPlanner, {"horizon_h": 0.0}, r"horizon_h must be a finite number > 0"),
        (SQPPlanner, {"cost": {"w_u": -0.1}}, r"w_u must be a finite number >= 0"),
        (SQPPlanner, {"tol": 0}, r"tol must be a finite number > 0"),
        (SQPPlanner, {"tol_cost": float("nan")}, r"tol_cost must be a finite number"),
        (SQPPlanner, {"max_iter": 0}, r"max_iter must be an integer >= 1"),
        (SQPPlanner, {"spline_degree": 4}, r"spline_degree must be an integer in 1\.\.3"),
        (SQPPlanner, {"cost": {"length_scale_km": -1.0}}, r"length_scale_km must be"),
        (SQPPlanner, {"cost": {"w_q": 1.0}}, r"cost must be a mapping of .*, got w_q"),
        (SQPPlanner, {"wind": "truths"}, r"wind must be one of forecast, truth"),
        (SQPPlanner, {"hessian": "newton"}, r"hessian must be one of exact, vertical, gauss-newton"),
        (SQPPlanner, {"multistart_every": 0}, r"multistart_every must be an integer >= 1"),
        (SQPPlanner, {"n_screen": -1}, r"n_screen must be an integer >= 0"),
        (SQPPlanner, {"warm_max_iter": 0}, r"warm_max_iter must be an integer >= 1"),
        (SQPPlanner, {"n_level_starts": -1}, r"n_level_starts must be an integer >= 0"),
        (SQPPlanner, {"qp": "ipn"}, r"qp='ipn': not a QP solver; use one of ipm, qpoases, daqp, osqp, proxqp"),
        (SQPPlanner, {"qp": 3}, r"qp=3: not a QP solver"),
        (RTIPlanner, {"rti_iter": 0}, r"rti_iter must be an integer >= 1"),
        (RTIPlanner, {"first_hessian": "gn"}, r"first_hessian must be one of"),
    ],
)
def test_constructors_refuse_bad_values_naming_the_key(cls, kw, match):
    with pytest.raises(ValueError, match=match):
        cls(**kw)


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
        C[N // 2 :, 0] = -first
        p.reset()
        res = p.plan(x0, 0.0, C)
        assert res.success
        assert first * res.u[0] > 0.5 and np.min(first * res.u) < -0.5
        np.testing.assert_allclose(res.x, numpy_euler(p, x0, res.u, C), atol=1e-3)


def test_gradient_and_exact_hessian_match_finite_differences(monkeypatch):
    p = make(basis=two_layer_basis(in_mode=True), n=8)
    P = p.problem_
    rng = np.random.default_rng(3)
    x0n = np.array([0.3, -0.2, 0.45])
    A = rng.uniform(-1, 1, (2, 8))
    u = rng.uniform(-0.5, 0.5, 8)
    X, _ = P.rollout(x0n, u, A)
    grad, H_gn = P.gradient_hessian(X, u, A, "gauss-newton")
    h = 1e-6
    fd = np.array([(P.rollout(x0n, u + h * e, A)[1] - P.rollout(x0n, u - h * e, A)[1]) / (2 * h) for e in np.eye(8)])
    np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-8)
    # exact Hessian by central differences of the gradient; the eigenvalue clipping is switched
    # off so the exact curvature itself is compared, whatever the sign of its eigenvalues
    Hfd = np.array(
        [
            (
                P.gradient_hessian(*_roll(P, x0n, u + h * e, A), A, "gauss-newton")[0]
                - P.gradient_hessian(*_roll(P, x0n, u - h * e, A), A, "gauss-newton")[0]
            )
            / (2 * h)
            for e in np.eye(8)
        ]
    )
    Hfd = 0.5 * (Hfd + Hfd.T)
    monkeypatch.setattr("romexp.planners.condensed.convexify", lambda H: H)
    _, H = P.gradient_hessian(X, u, A, "exact")
    assert np.linalg.norm(Hfd - H_gn) > 1e-2 * np.linalg.norm(Hfd)  # the curvature term matters here
    np.testing.assert_allclose(H, Hfd, rtol=1e-4, atol=1e-6 * np.abs(Hfd).max())


def test_convexify_clips_only_what_is_needed():
    from romexp.planners.condensed import convexify

    rng = np.random.default_rng(0)
    V = np.linalg.qr(rng.standard_normal((6, 6)))[0]
    pd = (V * np.array([1.0, 2, 3, 4, 5, 6])) @ V.T
    assert convexify(pd) is pd  # positive definite: returned as it is
    H = convexify((V * np.array([-2.0, -1e-3, 0.5, 1, 2, 3])) @ V.T)
    np.testing.assert_allclose(np.linalg.eigvalsh(H), [3e-8, 3e-8, 0.5, 1, 2, 3], rtol=1e-6, atol=1e-12)


def _roll(P, x0n, u, A):
    X, _ = P.rollout(x0n, u, A)
    return X, u


def test_warm_start_needs_fewer_iterations_than_cold():
    tight = dict(n_starts=0, n_level_starts=0, tol=1e-7, tol_cost=1e-12, warm_max_iter=None, hessian="exact")
    basis = two_layer_basis(in_mode=True)
    t = np.arange(N + 2) * DT
    C = np.column_stack([0.8 * np.cos(t / 2e4), 0.5 + 0.5 * np.sin(t / 1e4)])  # a drifting forecast
    p = make(basis=basis, **tight)
    first = p.plan(np.array([0.0, 0.0, 25.0e3]), 0.0, C[: N + 1])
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
    p = make(n_starts=3, n_level_starts=0, multistart_every=1)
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


def _casadi_stage_functions(p):
    """CasADi references of the stage Jacobian d(dv)/dx~ (2x3) and of lambda . d2(dv)/dx~2, mapped over N."""
    L, Hz, N = p.L, p.Hz, p.N
    xs, a, lam = ca.SX.sym("x", 3), ca.SX.sym("a", p.r), ca.SX.sym("lam", 2)
    dv = (p.dt / L) * p.interpolant.function(ca.vertcat(L * xs[0], L * xs[1], p.z_min + Hz * xs[2]), a)
    jac = ca.Function("wind_jac", [xs, a], [ca.jacobian(dv, xs)]).map(N)
    exact = ca.Function("curv_exact", [xs, a, lam], [ca.hessian(ca.dot(lam, dv), xs)[0]]).map(N)
    vert = ca.Function("curv_vertical", [xs, a, lam], [ca.jacobian(ca.jacobian(ca.dot(lam, dv), xs[2]), xs[2])]).map(N)
    return jac, {"exact": exact, "vertical": vert}


def _qp_data_reference(p, X, u, A, hess):
    """The original formulation: CasADi stage Jacobian and curvature, loop recursions, eigh clipping."""
    P = p.problem_
    N, c = p.N, p.c
    jac, curv = _casadi_stage_functions(p)
    D = np.asarray(jac(X[:, :N], A)).reshape(2, N, 3).transpose(1, 0, 2)
    S = np.zeros((N + 1, 3, N))
    for i in range(N):
        S[i + 1, :2] = S[i, :2] + D[i] @ S[i]
        S[i + 1, 2] = S[i, 2]
        S[i + 1, 2, i] = c
    e = X[:2] - P.target_n[:, None]
    Sh = S[:, :2, :]
    grad = 2.0 * np.einsum("ikn,ik->n", Sh, (P.q[:, None] * e.T)) + 2.0 * P.ru * u
    Q2 = (np.sqrt(P.q)[:, None, None] * Sh).reshape(2 * (N + 1), N)
    H = 2.0 * (Q2.T @ Q2) + 2.0 * P.ru * np.eye(N)
    if hess == "gauss-newton":
        return grad, H
    lam = np.zeros((N + 1, 3))
    lam[N, :2] = 2.0 * P.q[N] * e[:, N]
    for i in range(N - 1, 0, -1):
        lam[i] = lam[i + 1] + np.r_[D[i].T @ lam[i + 1, :2]]
        lam[i, :2] += 2.0 * P.q[i] * e[:, i]
    if hess == "exact":
        M = np.asarray(curv["exact"](X[:, :N], A, lam[1:, :2].T)).reshape(3, N, 3).transpose(1, 0, 2)
        H = H + S[1:N].reshape(-1, N).T @ (M[1:] @ S[1:N]).reshape(-1, N)
    else:
        m = np.asarray(curv["vertical"](X[:, :N], A, lam[1:, :2].T)).ravel()
        H = H + S[1:N, 2, :].T @ (m[1:, None] * S[1:N, 2, :])
    H = 0.5 * (H + H.T)
    w, V = np.linalg.eigh(H)
    H = (V * np.maximum(w, max(1e-8 * np.max(np.abs(w)), 1e-12))) @ V.T
    return grad, 0.5 * (H + H.T)


@pytest.mark.parametrize("hess", ["gauss-newton", "vertical", "exact"])
def test_qp_data_matches_the_casadi_loop_reference(hess):
    """NumPy spline derivatives + banded solves == CasADi derivatives + loop recursions."""
    p = make(basis=two_layer_basis(in_mode=True), n=24)
    rng = np.random.default_rng(11)
    A = rng.uniform(-1, 1, (2, 24))
    for z0 in (0.45, 1.0):  # 1.0: the path starts on the top face of the grid (clamp factor 1/2)
        x0n = np.array([0.3, -0.2, z0])
        u = rng.uniform(-0.9, 0.9, 24)
        X, _ = p.problem_.rollout(x0n, u, A)
        g, H = p.problem_.gradient_hessian(X, u, A, hess)
        g0, H0 = _qp_data_reference(p, X, u, A, hess)
        np.testing.assert_allclose(g, g0, rtol=1e-9, atol=1e-12 * np.abs(g0).max())
        np.testing.assert_allclose(H, H0, rtol=1e-7, atol=1e-9 * np.abs(H0).max())


def test_level_starts_and_screening():
    p = make(n_starts=3, n_level_starts=3, n_screen=2, multistart_every=1)
    first = p.plan(np.array([0.0, 0.0, 18e3]), 0.0, coeffs())  # no warm start: every cold start
    assert len(first.info["cost_per_start"]) == 6 and "screened_cost" not in first.info
    assert p._cold_names() == ["hold", "climb", "descend", "level1", "level2", "level3"]
    for name in p._cold_names():
        z = 0.2 + p.c * np.cumsum(p._profile(name, 0.2))  # inside the band
        assert np.all(z >= -1e-12) and np.all(z <= 1 + 1e-12)
    z = 0.2 + p.c * np.cumsum(p._profile("level2", 0.2))  # heads for 0.5 at full rate, then holds
    assert z[-1] == pytest.approx(0.5) and np.all(np.diff(z) >= -1e-12)
    res = p.plan(first.x[1], DT, coeffs())  # a periodic re-check: warm + the 2 best-screened
    assert res.success
    assert len(res.info["screened_cost"]) == 6
    kept = sorted(res.info["screened_cost"], key=res.info["screened_cost"].get)[:2]
    assert set(res.info["cost_per_start"]) == {"warm", *kept}
    with pytest.raises(ValueError):
        SQPPlanner(n_level_starts=-1)
