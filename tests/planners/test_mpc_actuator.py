"""SQP / RTI with a real balloon's actuation (altitude-dependent rate table, discrete commands),
the DP start (experiment=sqp_dp) and the smoothed TWR cost (romexp.planners.base / condensed / costs)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hydra.utils import instantiate
from omegaconf import OmegaConf

import romexp
from helpers.configs import planner_yaml
from helpers.mpc_case import DT, Z_MAX, Z_MIN, N, coeffs, layer_u, two_layer_basis
from romexp.configcheck import ConfigTypeError, check_node
from romexp.data.grid import Grid
from romexp.interfaces import PlanningContext
from romexp.planners import CostSettings, DPPlanner, ForwardDPPlanner, RTIPlanner, SQPPlanner
from romexp.planners.costs import StationCost
from romexp.rom.basis import ModalBasis
from romexp.sim.actuator import RateTable, Symmetric

CONF = Path(romexp.__file__).parent / "conf" / "planner"
DP_START = {"_target_": "romexp.planners.dp.DPPlanner", "horizon_h": N * DT / 3600.0}


@pytest.fixture(scope="module")
def table(tmp_path_factory) -> Path:
    """Climb and sink limits that change by a factor of 5 over the band (u_max = 1 m/s)."""
    p = tmp_path_factory.mktemp("act") / "rates.csv"
    p.write_text("altitude_km,climb_mps,sink_mps\n15,1.0,0.2\n20,0.6,0.5\n25,0.4,0.8\n30,0.2,1.0\n")
    return p


def ctx(actuator, basis=None, target_x=3e5, n=N, u_max=None) -> PlanningContext:
    return PlanningContext(
        basis=basis if basis is not None else two_layer_basis(),
        dt=DT,
        n_steps=n,
        target=np.array([target_x, 0.0]),
        z_min=Z_MIN,
        z_max=Z_MAX,
        u_max=u_max or getattr(actuator, "u_max", 1.0),
        radius=5e4,
        actuator=actuator,
    )


def planner(kind, context, **kw):
    cls = RTIPlanner if kind == "rti" else SQPPlanner
    p = cls(horizon_h=context.n_steps * DT / 3600.0, initial=DP_START if kind == "sqp_dp" else None, **kw)
    p.setup(context)
    return p


def sweep_reference(act, u, z0, dt=DT):
    """The projection written out plainly in metres: clip to the bounds at z, clip z to the band."""
    out, z = [], z0
    for ui in u:
        lo, hi = act.bounds(z)
        ui = min(max(ui, float(lo)), float(hi))
        zn = min(max(z + dt * ui, Z_MIN), Z_MAX)
        out.append((zn - z) / dt)
        z = zn
    return np.array(out)


# ----------------------------------------------------------------------- bounds
@pytest.mark.parametrize("discrete", [False, True])
@pytest.mark.parametrize("kind", ["sqp", "rti", "sqp_dp"])
def test_bounds_hold_at_every_step_of_every_plan_with_the_rate_table(table, kind, discrete):
    act = RateTable(str(table), discrete=discrete)
    p = planner(kind, ctx(act))
    x = np.array([0.0, 0.0, 21.5e3])  # in the westward layer, the target east: climb
    for k in range(5):
        res = p.plan(x, k * DT, coeffs())
        assert res.success, res.message
        lo, hi = act.bounds(res.x[:-1, 2])  # at the plan's own altitudes
        assert np.all(res.u >= lo - 1e-12) and np.all(res.u <= hi + 1e-12)
        assert np.all(res.x[1:, 2] >= Z_MIN - 1e-6) and np.all(res.x[1:, 2] <= Z_MAX + 1e-6)
        np.testing.assert_allclose(np.diff(res.x[:, 2]), DT * res.u, atol=1e-6)
        # the bound is active: it climbs at the table's rate (0.54 m/s at 21.5 km, not u_max = 1)
        assert res.u[0] == pytest.approx(float(act.bounds(x[2])[1]), abs=1e-9) and res.u[0] < 0.95
        u = float(act.apply(res.u[0], x[2]))  # discrete: the nearest command, here "up"
        assert u == pytest.approx(res.u[0], abs=1e-9)
        x = x + DT * np.array([layer_u(x[2]), 0.0, u])


def test_descent_is_limited_by_the_sink_rate(table):
    act = RateTable(str(table))
    p = planner("sqp", ctx(act, target_x=-3e5))  # target west: sink into the westward layer
    z0 = 23.0e3
    res = p.plan(np.array([0.0, 0.0, z0]), 0.0, coeffs())
    lo, _ = act.bounds(res.x[:-1, 2])
    assert res.u[0] == pytest.approx(float(act.bounds(z0)[0][()]), abs=1e-9)  # -0.68 m/s
    assert np.all(res.u >= lo - 1e-12) and res.u[0] > -0.75


# ------------------------------------------------------------------- projection
def test_projection_is_the_forward_sweep_and_idempotent(table):
    act = RateTable(str(table))
    P = planner("sqp", ctx(act)).problem_
    rng = np.random.default_rng(5)
    Hz = Z_MAX - Z_MIN
    for z0m in (17e3, 22.5e3, 28.6e3):
        z0 = (z0m - Z_MIN) / Hz
        u = rng.uniform(-1.5, 1.5, N)
        v = P.feasible(u, z0)
        np.testing.assert_allclose(v, sweep_reference(act, u, z0m), rtol=0, atol=1e-12)
        np.testing.assert_array_equal(P.feasible(v, z0), v)  # a feasible sequence is kept as it is
        z = z0m + DT * np.concatenate([[0.0], np.cumsum(v)])
        lo, hi = act.bounds(z[:-1])
        assert np.all(v >= lo - 1e-12) and np.all(v <= hi + 1e-12)
        assert np.all(z >= Z_MIN - 1e-6) and np.all(z <= Z_MAX + 1e-6)
    # cold profiles: full rate is the table's rate at each altitude, to the band's edge
    z0 = (18e3 - Z_MIN) / Hz
    climb = P.profile("climb", z0)
    np.testing.assert_allclose(climb, sweep_reference(act, np.full(N, 10.0), 18e3), atol=1e-12)
    assert climb[0] == pytest.approx(0.76) and np.all(np.diff(climb) < 0)  # slower as it rises
    descend = P.profile("descend", z0)
    np.testing.assert_allclose(descend, sweep_reference(act, np.full(N, -10.0), 18e3), atol=1e-12)
    assert descend[0] == pytest.approx(-0.38) and 18e3 + DT * descend.sum() == pytest.approx(Z_MIN)


def test_inputs_the_qp_keeps_at_a_bound_follow_the_bound_to_their_new_altitude(table):
    act = RateTable(str(table))
    P = planner("sqp", ctx(act)).problem_
    z0m = 18e3
    z0 = (z0m - Z_MIN) / (Z_MAX - Z_MIN)
    u = P.profile("climb", z0)  # every input at its upper bound
    lbx, ubx, _, _ = P.qp_bounds(u, z0)
    np.testing.assert_allclose(ubx, 0.0, atol=1e-12)
    du = np.zeros(N)
    du[0] = -0.3  # climb less at first: every later altitude is lower, where the climb is faster
    pin = P.qp_pins(du, lbx, ubx)
    np.testing.assert_array_equal(pin, [0] + [1] * (N - 1))
    v = P.step_project(u + du, z0, pin)
    assert v[0] == pytest.approx(u[0] - 0.3)
    z = z0m + DT * np.concatenate([[0.0], np.cumsum(v)])
    np.testing.assert_allclose(v[1:], act.bounds(z[1:-1])[1], atol=1e-12)  # still full climb there
    assert np.all(v[1:] > u[1:])  # ... which is faster than at the old altitudes
    # without the pins the sweep would keep the old (now interior) speeds
    w = P.step_project(u + du, z0)
    np.testing.assert_allclose(w, u + du, atol=1e-12)


def test_outside_the_band_it_returns_at_the_actuators_rate(table):
    act = RateTable(str(table))
    p = planner("sqp", ctx(act))
    res = p.plan(np.array([0.0, 0.0, Z_MAX + 1500.0]), 0.0, coeffs())  # 2.6 steps of the fastest sink
    assert res.success, res.message
    lo, hi = act.bounds(res.x[:-1, 2])
    assert np.all(res.u >= lo - 1e-12) and np.all(res.u <= hi + 1e-12)
    np.testing.assert_allclose(res.u[:2], lo[:2], atol=1e-9)  # returns at the table's sink rate
    assert np.all(res.x[3:, 2] <= Z_MAX + 1e-6)


# ------------------------------------------------------------ symmetric unchanged
class BoxActuator:
    """|u| <= 1 written as a generic actuator (not ``Symmetric``): takes the general code path."""

    discrete, u_max = False, 1.0

    def bounds(self, z):
        return -np.ones(np.shape(z)), np.ones(np.shape(z))


@pytest.mark.parametrize("kind", ["sqp", "rti"])
def test_symmetric_actuator_plans_exactly_as_without_one(kind):
    x = np.array([0.0, 0.0, 21.5e3])
    plans = {}
    for name, act in (("none", None), ("symmetric", Symmetric(1.0)), ("generic", BoxActuator())):
        p = planner(kind, ctx(act, u_max=1.0))
        out, xk = [], x.copy()
        for k in range(3):
            res = p.plan(xk, k * DT, coeffs())
            out.append(res.u)
            xk = res.x[1]
        plans[name] = np.array(out)
    np.testing.assert_array_equal(plans["symmetric"], plans["none"])  # the closed forms: bit for bit
    np.testing.assert_allclose(plans["generic"], plans["none"], atol=1e-6)  # the sweep agrees


# ----------------------------------------------------------------- DP start
def far_layer_context(n=24) -> PlanningContext:
    """Target 100 km east, start at 23 km in a mild westward layer whose local gradient says
    climb; the good eastward layer (18.5-20 km) lies below a westward barrier (20-21.5 km) and
    above a westward bottom layer (16-18.5 km): climb, hold and descend all lose it."""

    def u_of_z(z):
        z = np.asarray(z) / 1e3
        t = lambda a: 0.5 * (1 + np.tanh((z - a) / 0.3))  # noqa: E731
        return (
            -8.0 * (1 - t(18.5))
            + 8.0 * (t(18.5) - t(20.0))
            - 6.0 * (t(20.0) - t(21.5))
            + t(21.5) * (-1.0 + 0.3 * (z - 23.0))
        )

    g = Grid(x=np.linspace(-3e5, 3e5, 25), y=np.linspace(-3e5, 3e5, 25), z=np.linspace(15e3, 30e3, 61))
    Z, Y, _ = np.meshgrid(g.z, g.y, g.x, indexing="ij")
    zero = np.zeros_like(Z)
    basis = ModalBasis(
        g,
        ("u", "v"),
        np.ones(2),
        np.stack([u_of_z(Z), zero]),
        np.stack([np.stack([0.1 * np.cos(Y / 3e5), zero])]),
        np.ones(1),
    )
    return PlanningContext(
        basis=basis, dt=DT, n_steps=n, target=np.array([1e5, 0.0]), z_min=Z_MIN, z_max=Z_MAX, u_max=1.0, radius=5e4
    )


def test_sqp_from_dp_finds_the_far_layer_that_plain_sqp_misses():
    c = far_layer_context()
    x0, C = np.array([0.0, 0.0, 23e3]), np.zeros((c.n_steps + 1, 1))
    kw = dict(horizon_h=4.0, n_starts=3, n_level_starts=0)
    sqp = SQPPlanner(**kw)
    sqp.setup(c)
    plain = sqp.plan(x0, 0.0, C)
    both = SQPPlanner(initial=dict(DP_START, horizon_h=4.0), **kw)
    both.setup(c)
    res = both.plan(x0, 0.0, C)
    dp = DPPlanner(horizon_h=4.0)
    dp.setup(c)
    dres = dp.plan(x0, 0.0, C)
    dp_cost = sqp.problem_.rollout(sqp._normalise(x0), dres.u / c.u_max, sqp._coeff_matrix(C))[1]
    assert plain.success and res.success and dres.success
    assert plain.x[-1, 2] > 25e3 and plain.cost > 2.5  # every cold start ends up high, ~95 km off
    assert res.info["winner"] == "initial" and 18.5e3 < res.x[-1, 2] < 20.5e3  # rides the good layer
    assert res.cost <= dp_cost + 1e-12 and res.cost <= plain.cost
    assert res.cost < 0.35 * plain.cost and abs(res.x[-1, 0] - 1e5) < 3e4
    assert set(res.info["cost_per_start"]) == {"initial", "hold", "climb", "descend"}


def test_the_dp_start_is_replanned_at_every_multistart_and_survives_screening():
    c = far_layer_context(n=12)
    p = SQPPlanner(horizon_h=2.0, n_starts=3, n_level_starts=3, n_screen=1, multistart_every=2, initial="dp")
    p.setup(c)
    calls = []
    orig = p.initial.plan
    p.initial.plan = lambda *a: calls.append(a[1]) or orig(*a)
    x = np.array([0.0, 0.0, 23e3])
    for k in range(4):
        res = p.plan(x, k * DT, np.zeros((13, 1)))
        x = res.x[1]
        if k == 2:  # a screened re-check: warm + the best-screened cold start + the DP start
            assert set(res.info["cost_per_start"]) >= {"warm", "initial"} and len(res.info["cost_per_start"]) == 3
    assert calls == [0.0, 2 * DT]  # plans 0 and 2 are multistarts; t is passed through


# ------------------------------------------------------------------- TWR cost
def twr_problem(hess_kind="exact", **kw):
    p = planner(
        "sqp",
        ctx(None, basis=two_layer_basis(in_mode=True), n=8, u_max=1.0),
        cost=CostSettings(kind="twr", smooth_km=15.0, w_shape=0.3),
        **kw,
    )
    rng = np.random.default_rng(4)
    A = rng.uniform(-1, 1, (2, 8))
    x0n = np.array([0.9, -0.3, 0.45])  # 95 km from the target (radius 50 km): the slope of the logistic
    u = rng.uniform(-0.6, 0.6, 8)
    return p, p.problem_, x0n, A, u


def test_twr_cost_is_the_station_cost_in_metres():
    p, P, x0n, A, u = twr_problem()
    X, J = P.rollout(x0n, u, A)
    x = np.stack([X[0] * p.L, X[1] * p.L, Z_MIN + p.Hz * X[2]], axis=1)
    sc = StationCost(
        kind="twr",
        n_steps=8,
        target=np.array([3e5, 0.0]),
        radius=5e4,
        u_max=1.0,
        w_u=p.cost.w_u,
        w_terminal=p.cost.w_terminal,
        length_scale=p.L,
        w_shape=0.3,
        smooth=15e3,
    )
    assert J == pytest.approx(sc.total(x, u * 1.0), rel=1e-12)
    d = np.hypot(x[1:, 0] - 3e5, x[1:, 1])
    assert 0.3 < sc.position(x[1:, :2]).mean() and np.all(d > 2e4)  # the logistic is far from flat here


def test_twr_gradient_and_hessians_match_finite_differences(monkeypatch):
    _, P, x0n, A, u = twr_problem()
    n, h = 8, 1e-6
    X, _ = P.rollout(x0n, u, A)
    grad, H_gn = P.gradient_hessian(X, u, A, "gauss-newton")
    fd = np.array([(P.rollout(x0n, u + h * e, A)[1] - P.rollout(x0n, u - h * e, A)[1]) / (2 * h) for e in np.eye(n)])
    np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-8)

    def g(v):
        return P.gradient_hessian(P.rollout(x0n, v, A)[0], v, A, "gauss-newton")[0]

    Hfd = np.array([(g(u + h * e) - g(u - h * e)) / (2 * h) for e in np.eye(n)])
    Hfd = 0.5 * (Hfd + Hfd.T)
    monkeypatch.setattr("romexp.planners.condensed.convexify", lambda H: H)
    H = P.gradient_hessian(X, u, A, "exact")[1]
    np.testing.assert_allclose(H, Hfd, rtol=1e-4, atol=1e-6 * np.abs(Hfd).max())
    # generalised Gauss-Newton: sum_i q_i S_i' [d2 l / de2]_+ S_i with the sensitivities S_i and the
    # stage curvatures both by finite differences, the curvature's negative eigenvalues clipped
    S = np.array(
        [(P.rollout(x0n, u + h * e, A)[0][:2] - P.rollout(x0n, u - h * e, A)[0][:2]) / (2 * h) for e in np.eye(n)]
    ).transpose(2, 1, 0)  # (N + 1, 2, n)
    from romexp.planners.costs import twr_terms

    def dl(e):
        return twr_terms(e[None], P.radius_n, P.smooth_n, P.shape_n, order=1)[1][0]

    ref = 2.0 * P.ru * np.eye(n)
    E = X[:2].T - P.target_n
    clipped = 0
    for i in range(n + 1):
        L2 = np.array([(dl(E[i] + h * e) - dl(E[i] - h * e)) / (2 * h) for e in np.eye(2)])
        w, V = np.linalg.eigh(0.5 * (L2 + L2.T))
        clipped += int(np.any(w < 0))
        ref += P.q[i] * S[i].T @ ((V * np.maximum(w, 0.0)) @ V.T) @ S[i]
    assert clipped >= 3  # the radial curvature is negative outside the radius: the clipping matters
    np.testing.assert_allclose(H_gn, ref, rtol=1e-5, atol=1e-7 * np.abs(ref).max())


def test_twr_sqp_heads_into_the_station():
    p = planner("sqp", ctx(None, target_x=6e4, u_max=1.0), cost="twr")
    res = p.plan(np.array([0.0, 0.0, 21.5e3]), 0.0, coeffs())
    assert res.success and res.u[0] > 0.5  # climbs into the eastward layer
    assert np.hypot(*(res.x[-1, :2] - [6e4, 0.0])) < 5e4  # inside the radius at the horizon's end


# ---------------------------------------------------------------------- config
def _composed(overrides):
    from hydra import compose, initialize_config_dir

    from romexp.app import CONF_DIR

    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        return compose("config", overrides=list(overrides))


@pytest.mark.parametrize("preset, cls", [("sqp_dp", DPPlanner), ("sqp_dp_forward", ForwardDPPlanner)])
def test_sqp_dp_presets_compose_the_dp_option_as_the_start_on_the_same_settings(preset, cls):
    cfg = _composed([f"experiment={preset}", "planner.horizon_h=3", "planner/cost=twr", "planner.cost.w_u=0.2"])
    assert cfg.planner.initial._target_ == f"{cls.__module__}.{cls.__name__}"  # the planner group's own option
    check_node("planner", cfg.planner)
    p = instantiate(cfg.planner, _convert_="all")
    assert isinstance(p, SQPPlanner) and type(p.initial) is cls
    assert p.initial.horizon_h == p.horizon_h == 3.0
    assert p.initial.cost == p.cost == CostSettings(kind="twr", w_u=0.2)
    # the start's own keys are the DP option's (planner/<dp>.yaml), not copies
    opt = OmegaConf.load(CONF / f"{'dp' if cls is DPPlanner else 'dp_forward'}.yaml")
    assert p.initial.n_alt == opt.n_alt and p.initial.n_commands == opt.n_commands
    bad = cfg.planner.copy()
    OmegaConf.set_struct(bad, False)
    bad.initial.n_altz = 3
    with pytest.raises(ConfigTypeError, match=rf"planner\.initial\.n_altz: not a parameter of {cls.__name__}"):
        check_node("planner", bad)


def test_a_start_planner_from_the_command_line():
    cfg = _composed(["+planner@planner.initial=dp"])
    p = instantiate(cfg.planner, _convert_="all")
    assert isinstance(p, SQPPlanner) and type(p.initial) is DPPlanner


@pytest.mark.parametrize(
    "key, value, match",
    [
        ("cost", 3, r"^planner\.cost=3: expected CostSettings or a string"),
        ("cost.smooth_km", "abc", r"^planner\.cost\.smooth_km='abc': expected a number"),
        ("cost.w_shape", [1], r"^planner\.cost\.w_shape=\[1\]: expected a number"),
        ("wind", 1, r"^planner\.wind=1: expected a string"),
        ("initial", 3, r"^planner\.initial=3: expected a string or a mapping or null"),
        ("costt", "twr", r"^planner\.costt: not a parameter of SQPPlanner; valid keys: .*cost, wind"),
    ],
)
def test_new_keys_are_type_checked_naming_the_key(key, value, match):
    for name in ("sqp", "rti"):
        cfg = OmegaConf.create(planner_yaml(name))
        OmegaConf.update(cfg, key, value, force_add=True)
        with pytest.raises(
            ConfigTypeError, match=match.replace("SQPPlanner", "SQPPlanner" if name == "sqp" else "RTIPlanner")
        ):
            check_node("planner", cfg)


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"cost": "time"}, r"cost must be one of quadratic, twr, got 'time'"),
        ({"cost": {"smooth_km": 0.0}}, r"smooth_km must be a finite number > 0"),
        ({"cost": {"w_shape": -1.0}}, r"w_shape must be a finite number >= 0"),
        ({"cost": 3}, r"cost must be one of quadratic, twr or a mapping of the cost settings, got 3"),
        ({"initial": "dpp"}, r"initial='dpp': not a start planner; use null, dp or"),
        ({"initial": {"horizon_h": 6.0}}, r"initial: a start planner mapping needs a _target_"),
        ({"initial": 3}, r"initial=3: not a planner"),
    ],
)
def test_constructors_refuse_bad_new_values(kw, match):
    for cls in (SQPPlanner, RTIPlanner):
        with pytest.raises(ValueError, match=match):
            cls(**kw)
