"""Forward dynamic programming over the reachable states (romexp.planners.dp_forward)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.interpolate import RegularGridInterpolator

from helpers.two_layer import DT, U_MAX, Z_MAX, Z_MIN, C, N, basis_two_layer, ctx, rate_table
from romexp.planners.dp import DPPlanner
from romexp.planners.dp_forward import ForwardDPPlanner, merge


def planner(target_x=2e5, actuator=None, basis=None, n=N, **kw):
    kw.setdefault("stage_min", 20.0)  # 2 steps per stage
    p = ForwardDPPlanner(horizon_h=n * DT / 3600.0, **kw)
    p.setup(ctx(basis_two_layer() if basis is None else basis, target_x, actuator, n=n))
    return p


def test_own_parameters_and_no_subclass_of_the_backward_dp():
    p = ForwardDPPlanner()  # planner/dp_forward.yaml; the shared checks: test_dp_common.py
    assert (p.horizon_h, p.cost.kind, p.stage_min, p.cell_km) == (12.0, "quadratic", 60.0, 10.0)
    for bad in (dict(stage_min=0.0), dict(cell_km=-1.0), dict(max_states=0), dict(cell_alt_m=0.0)):
        with pytest.raises(ValueError, match=next(iter(bad))):
            ForwardDPPlanner(**bad)
    assert not isinstance(p, DPPlanner)  # a sibling sharing dp_setup, not a subclass breaking its base


def _wind_reference(p, coeffs):
    """The wind of every step at arbitrary points, trilinear between the nodes (SciPy), clamped."""
    W = p.winds(coeffs)
    lo = np.array([p.xs_[0], p.ys_[0], p.zs_[0]])
    hi = np.array([p.xs_[-1], p.ys_[-1], p.zs_[-1]])
    fs = [[RegularGridInterpolator((p.zs_, p.ys_, p.xs_), W[i, ..., m]) for m in range(2)] for i in range(p.N)]
    return lambda i, x: np.array([f(np.clip(x, lo, hi)[::-1][None])[0] for f in fs[i]])


def _euler(p, x0, fractions_per_stage, wind):
    """The agent model of the module docstring under one fraction per stage, by hand."""
    x = [np.asarray(x0, float)]
    u = []
    for (i0, k), f in zip(p.stages_, fractions_per_stage, strict=True):
        for i in range(i0, i0 + k):
            z = x[-1][2]
            lo, hi = p.actuator.bounds(z)
            cmd = f * hi if f > 0 else -f * lo
            zn = float(np.clip(z + DT * cmd, min(z, Z_MIN), max(z, Z_MAX)))
            u.append(cmd if p.actuator.discrete else (zn - z) / DT)
            v = wind(i, x[-1])
            x.append(np.array([x[-1][0] + DT * v[0], x[-1][1] + DT * v[1], zn]))
    return np.array(x), np.array(u)


@pytest.mark.parametrize("cost", ["quadratic", "twr"])
def test_no_merge_is_the_exhaustive_search(cost):
    """With cells far below the spread of the paths nothing merges: the plan is the best of all
    n_commands^stages command sequences (enumerated and rolled out by hand), and its J is exact."""
    rng = np.random.default_rng(0)
    basis = basis_two_layer()
    basis.modes = rng.normal(size=(2,) + basis.mean.shape) * 3.0
    n = 6
    p = planner(1.5e5, basis=basis, n=n, cost=cost, cell_km=1e-6, cell_alt_m=1e-3)
    coeffs = rng.normal(size=(n + 1, 2))
    x0 = np.array([0.0, 2e4, 21.5e3])
    res = p.plan(x0, 0.0, coeffs)
    wind = _wind_reference(p, coeffs)
    best = np.inf
    for seq in itertools.product(p.fractions_, repeat=len(p.stages_)):
        x, u = _euler(p, x0, seq, wind)
        best = min(best, p.cost_.total(x, u))
    assert len(p.stages_) == 3 and p.fractions_.size == 5
    assert res.cost == pytest.approx(best, rel=1e-10)
    assert res.cost == pytest.approx(p.cost_.total(res.x, res.u), rel=1e-12)  # J of the returned path
    assert res.info["value"] == pytest.approx(res.cost, rel=1e-12)  # the search's cost-to-come is that J
    assert res.info["states"] == 5 ** len(p.stages_)  # no merge happened


def test_path_is_the_euler_model_and_merging_only_costs_a_little():
    rng = np.random.default_rng(1)
    basis = basis_two_layer()
    basis.modes = rng.normal(size=(2,) + basis.mean.shape) * 3.0
    n = 8
    coeffs = rng.normal(size=(n + 1, 2))
    x0 = np.array([0.0, 0.0, 20.0e3])
    exact = planner(1e5, basis=basis, n=n, cell_km=1e-6, cell_alt_m=1e-3).plan(x0, 0.0, coeffs)
    p = planner(1e5, basis=basis, n=n, cell_km=20.0)
    res = p.plan(x0, 0.0, coeffs)
    assert res.info["states"] < 5**4  # merging happened
    assert exact.cost <= res.cost <= exact.cost * 1.05
    seq = [p.fractions_[int(np.argmin(np.abs(p.fractions_ - res.u[i0] / U_MAX)))] for i0, _ in p.stages_]
    x, u = _euler(p, x0, seq, _wind_reference(p, coeffs))
    np.testing.assert_allclose(res.x, x, atol=1e-6)
    np.testing.assert_allclose(res.u, u, atol=1e-12)


def test_a_rate_table_plan_beats_holding_any_one_command(tmp_path):
    """(The layer it picks, the table's bounds and the other shared cases: test_dp_common.py.)"""
    p = planner(2e5, actuator=rate_table(tmp_path, False))
    res = p.plan(np.array([0.0, 0.0, 21.5e3]), 0.0, C())
    W = p.winds(C())
    for c in range(p.fractions_.size):
        assert res.cost <= p.rollout(res.x[0], np.full(len(p.stages_), c), W)[2] + 1e-12


def test_merge_keeps_the_cheapest_per_cell_then_caps():
    X = np.array([[0.0, 0, 0], [1, 1, 0], [12, 0, 0], [14, 3, 0], [0, 0, 25], [3, 3, 3]])
    g = np.array([5.0, 2.0, 1.0, 0.5, 9.0, 2.0])
    keep = merge(X, g, cell=np.array([10.0, 10.0, 10.0]), origin=np.zeros(3), max_states=10)
    assert sorted(keep.tolist()) == [1, 3, 4]  # 1 beats 0 and ties 5 (first wins), 3 beats 2
    assert merge(X, g, np.array([10.0, 10.0, 10.0]), np.zeros(3), max_states=2).tolist() == [3, 1]


def test_no_value_function_and_the_same_setup_as_the_backward_dp():
    p = planner()
    assert not hasattr(p, "values") and not hasattr(p, "value_at") and not hasattr(p, "V_")
    # the nodes and the wind there come from the shared dp_setup: the backward DP refined
    # everywhere has the same ones
    ref = DPPlanner(horizon_h=p.horizon_h, refine_radius_km=1e9)
    ref.setup(p.context)
    for a in ("xs_", "ys_", "zs_", "tab_"):
        np.testing.assert_array_equal(getattr(p, a), getattr(ref, a))
    np.testing.assert_array_equal(p.winds(C(1.0)), ref.setup_.winds(np.ones((N, 1))))


def test_stage_min_must_be_whole_steps():
    from romexp.errors import ConfigError

    with pytest.raises(ConfigError, match=r"planner\.stage_min=15: must be a whole number of sampling steps of 10 min"):
        planner(stage_min=15.0)
    assert planner(stage_min=20.0).stages_[0] == (0, 2)
