"""planner.wind=truth on every planner: it plans in the TRUE wind of the test span
(PlanningContext.truth, written exactly on its own POD modes, romexp.planners.truth), the forecast
passed to plan is ignored, and the plan is the one the same planner makes when it is handed the true
coefficients on the truth's basis (what the former OraclePlanner and planner=dp_oracle did)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from helpers.models import dataset_from_basis, small_grid, smooth_orthonormal_basis
from romexp.interfaces import PlanningContext
from romexp.planners import DPPlanner, ForwardDPPlanner, GreedyPlanner, HoldPlanner, RTIPlanner, SQPPlanner
from romexp.planners.truth import TruthWind, interpolate_coeffs, truth_modes
from romexp.sim.truth import TrueWind

PLANNERS = {
    "hold": lambda **kw: HoldPlanner(horizon_h=1.0, **kw),
    "greedy": lambda **kw: GreedyPlanner(horizon_h=1.0, **kw),
    "sqp": lambda **kw: SQPPlanner(horizon_h=1.0, n_starts=1, **kw),
    "rti": lambda **kw: RTIPlanner(horizon_h=1.0, n_starts=1, **kw),
    "dp": lambda **kw: DPPlanner(horizon_h=1.0, n_alt=9, **kw),
    "dp_forward": lambda **kw: ForwardDPPlanner(horizon_h=1.0, n_alt=9, stage_min=20.0, **kw),
}


def _context(basis, truth, n=6):
    return PlanningContext(
        basis=basis,
        dt=600.0,
        n_steps=n,
        target=np.array([0.0, 0.0]),
        z_min=15e3,
        z_max=30e3,
        u_max=1.0,
        radius=50e3,
        truth=truth,
    )


@pytest.fixture(scope="module")
def case():
    basis = smooth_orthonormal_basis(small_grid(), r=4, seed=2)
    a = np.cumsum(np.random.default_rng(0).standard_normal((8, 4)), axis=0) * 3.0
    return basis, a, dataset_from_basis(basis, a)


def test_truth_basis_reproduces_the_true_wind_between_snapshots(case):
    basis, a, truth = case
    tw = TruthWind.from_truth(truth)
    ref = TrueWind(truth, ("u", "v"))
    for t in (0.0, 1800.0, 3600.0 * 2.5):
        np.testing.assert_allclose(tw.basis.reconstruct(tw.at(t, 600.0, 3)[0]), ref.field(t), atol=1e-9)
    np.testing.assert_allclose(tw.basis.reconstruct(tw.coeffs), basis.reconstruct(a)[:, :2], atol=1e-9)


@pytest.mark.parametrize("name", sorted(PLANNERS))
def test_wind_truth_plans_in_the_true_wind_and_ignores_the_forecast(name, case):
    basis, _, truth = case
    x0, t = np.array([-1.2e5, 6e4, 2.2e4]), 1800.0
    oracle = PLANNERS[name](wind="truth")
    assert oracle.uses_truth
    oracle.setup(_context(basis, truth))
    r1 = oracle.plan(x0, t, np.zeros((7, 4)))
    if hasattr(oracle, "reset"):
        oracle.reset()
    r2 = oracle.plan(x0, t, np.full((7, 4), 50.0))
    assert r1.success and r2.success
    np.testing.assert_allclose(r1.u, r2.u, atol=1e-9)  # the forecast passed in is ignored
    # the same planner in the forecast mode, set up on the truth's basis and handed the true
    # coefficients (the former OraclePlanner / planner=dp_oracle), plans the same path
    tb, times, coeffs = truth_modes(truth)
    plain = PLANNERS[name]()
    assert not plain.uses_truth
    plain.setup(dataclasses.replace(_context(basis, None), basis=tb))
    r3 = plain.plan(x0, t, interpolate_coeffs(times, coeffs, t, 600.0, 6))
    np.testing.assert_allclose(r1.u, r3.u, atol=1e-12)
    np.testing.assert_allclose(r1.x, r3.x, atol=1e-6)
    if np.isfinite(r1.cost):
        assert r1.cost == pytest.approx(r3.cost, rel=1e-12)


def test_sqp_in_the_truth_predicts_an_euler_path_in_the_true_wind(case):
    basis, _, truth = case
    p = SQPPlanner(horizon_h=1.0, n_starts=1, wind="truth")
    p.setup(_context(basis, truth))
    x0 = np.array([-1e5, 5e4, 2.2e4])
    res = p.plan(x0, 1800.0, np.zeros((7, 4)))
    coeffs = p.truth_.at(1800.0, p.dt, p.N)
    x = x0.copy()
    for i in range(6):
        v = p.interpolant(x[None], coeffs[i])[0]
        x = x + 600.0 * np.array([v[0], v[1], res.u[i]])
        np.testing.assert_allclose(res.x[i + 1], x, rtol=1e-9, atol=1e-6)


def test_a_start_planner_in_the_truth_makes_the_sqp_ask_for_it():
    sqp = SQPPlanner(horizon_h=1.0, n_starts=1, initial=DPPlanner(horizon_h=1.0, n_alt=9, wind="truth"))
    assert sqp.uses_truth and not SQPPlanner().uses_truth


@pytest.mark.parametrize("name", sorted(PLANNERS))
def test_wind_truth_needs_the_truth_and_wind_takes_two_values(name, case):
    basis = case[0]
    with pytest.raises(ValueError, match="true wind"):
        PLANNERS[name](wind="truth").setup(_context(basis, None))
    with pytest.raises(ValueError, match=r"wind must be one of forecast, truth, got 'reanalysis'"):
        PLANNERS[name](wind="reanalysis")
