"""planner=dp_oracle: the DP planning in the TRUE wind (PlanningContext.truth), not the forecast."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from conftest import dataset_from_basis, small_grid, smooth_orthonormal_basis
from romexp.planners.dp import DPPlanner
from romexp.planners.oracle import truth_modes
from test_oracle import _context as _ctx  # the same planning context as the SQP oracle's tests


def test_dp_oracle_plans_in_the_truth_and_ignores_the_forecast():
    basis = smooth_orthonormal_basis(small_grid(), r=3, seed=4)
    a = np.cumsum(np.random.default_rng(3).standard_normal((8, 3)), axis=0) * 3.0
    truth = dataset_from_basis(basis, a)
    x0, t = np.array([-1.2e5, 6e4, 2.2e4]), 1800.0
    oracle = DPPlanner(horizon_h=1.0, n_alt=9, wind="truth")
    oracle.setup(_ctx(basis, truth))
    r1 = oracle.plan(x0, t, np.zeros((7, 3)))
    r2 = oracle.plan(x0, t, np.full((7, 3), 50.0))
    np.testing.assert_array_equal(r1.u, r2.u)  # the forecast passed in is ignored
    # the same DP given the true coefficients on the truth's own basis plans the same path
    tb, times, coeffs = truth_modes(truth)
    plain = DPPlanner(horizon_h=1.0, n_alt=9)
    plain.setup(dataclasses.replace(_ctx(basis, truth), basis=tb))
    tt = t + 600.0 * np.arange(7)
    true_c = np.column_stack([np.interp(tt, times, c) for c in coeffs.T])
    r3 = plain.plan(x0, t, true_c)
    np.testing.assert_allclose(r1.u, r3.u)
    np.testing.assert_allclose(r1.x, r3.x)
    # its truth basis reproduces the snapshots
    np.testing.assert_allclose(tb.reconstruct(coeffs), basis.reconstruct(a)[:, :2], atol=1e-9)


def test_dp_oracle_needs_the_truth_and_a_known_wind_option():
    basis = smooth_orthonormal_basis(small_grid(), r=2)
    with pytest.raises(ValueError, match="true wind"):
        DPPlanner(horizon_h=1.0, wind="truth").setup(_ctx(basis, None))
    with pytest.raises(ValueError, match=r"planner\.wind"):
        DPPlanner(wind="reanalysis")
