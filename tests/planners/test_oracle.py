import numpy as np

from conftest import dataset_from_basis, small_grid, smooth_orthonormal_basis
from romexp.interfaces import PlanningContext
from romexp.planners import OraclePlanner
from romexp.sim.truth import TrueWind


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


def test_oracle_wind_is_the_truth_and_ignores_the_forecast():
    basis = smooth_orthonormal_basis(small_grid(), r=4, seed=2)
    rng = np.random.default_rng(0)
    a = np.cumsum(rng.standard_normal((7, 4)), axis=0) * 2.0
    truth = dataset_from_basis(basis, a)
    p = OraclePlanner(horizon_h=1.0, n_starts=1)
    p.setup(_context(basis, truth))
    # the oracle's basis reproduces every true snapshot, and between snapshots the true wind
    tw = TrueWind(truth, ("u", "v"))
    for t in (0.0, 1800.0, 3600.0 * 2.5):
        rec = p.truth_basis_.reconstruct(p.true_coeffs(t)[0])
        np.testing.assert_allclose(rec, tw.field(t), atol=1e-9)
    x0 = np.array([-1e5, 5e4, 2.2e4])
    r1 = p.plan(x0, 1800.0, np.zeros((7, 4)))
    p.reset()
    r2 = p.plan(x0, 1800.0, np.full((7, 4), 1e3))
    assert r1.success and r2.success
    np.testing.assert_allclose(r1.u, r2.u, atol=1e-9)
    # its predicted path is an Euler rollout in the true wind at the true times (spline in space)
    coeffs = p.true_coeffs(1800.0)
    x = x0.copy()
    for i in range(6):
        v = p.wind(x[None], coeffs[i])[0]
        x = x + 600.0 * np.array([v[0], v[1], r1.u[i]])
        np.testing.assert_allclose(r1.x[i + 1], x, rtol=1e-9, atol=1e-6)
