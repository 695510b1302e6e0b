"""DMD: exact discrete map and generator of a known affine system, segments, stabilization."""

import numpy as np
import pytest
import scipy.linalg

from helpers.known_quadratic import dataset, segment_times, to_pod_frame
from helpers.models import small_grid, smooth_orthonormal_basis
from romexp.rom.dmd import DMDModel, fit_dmd, sampling_step

R = 4
DT = 1800.0


def affine_system(seed=0, growth=None):
    """da/dt = G a + beta (1/s, m s-2): two damped rotations; growth sets one pair's rate."""
    rng = np.random.default_rng(seed)
    om1, om2 = 2 * np.pi / (10 * 3600), 2 * np.pi / (4 * 3600)
    d1 = -1 / (30 * 3600) if growth is None else growth
    blocks = np.zeros((R, R))
    blocks[:2, :2] = [[d1, om1], [-om1, d1]]
    blocks[2:, 2:] = [[-1 / (8 * 3600), om2], [-om2, -1 / (8 * 3600)]]
    S = np.linalg.qr(rng.standard_normal((R, R)))[0] + 0.3 * rng.standard_normal((R, R))
    G = S @ blocks @ np.linalg.inv(S)
    beta = 1e-4 * rng.standard_normal(R)
    A = scipy.linalg.expm(G * DT)
    c = np.linalg.solve(G, (A - np.eye(R)) @ beta)
    return G, beta, A, c


def run_map(A, c, n_seg=5, n=30, seed=1, scale=5.0):
    a0 = scale * np.random.default_rng(seed).standard_normal((n_seg, R))
    out = np.empty((n_seg, n, R))
    out[:, 0] = a0
    for k in range(1, n):
        out[:, k] = out[:, k - 1] @ A.T + c
    segs = [slice(i * n, (i + 1) * n) for i in range(n_seg)]
    return out.reshape(-1, R), segment_times(n_seg, n, DT), segs


def test_fit_dmd_recovers_map_and_generator_exactly():
    G, beta, A, c = affine_system()
    a, _t, segs = run_map(A, c)
    fit = fit_dmd(a, DT, segs, stabilize=False)
    np.testing.assert_allclose(fit.A, A, atol=1e-11)
    np.testing.assert_allclose(fit.c, c, atol=1e-11)
    np.testing.assert_allclose(fit.L, G, rtol=0, atol=1e-11 * np.abs(G).max() * 1e3)
    np.testing.assert_allclose(fit.b, beta, rtol=1e-8, atol=1e-14)
    # stabilize changes nothing for a stable system whose eigenvalues are above the floor
    fit_s = fit_dmd(a, DT, segs, stabilize=True)
    assert fit_s.n_stabilized == 0
    np.testing.assert_allclose(fit_s.L, fit.L, atol=1e-15)


def test_pairs_never_cross_segments():
    _G, _beta, A, c = affine_system()
    a, _t, segs = run_map(A, c)
    good = fit_dmd(a, DT, segs, stabilize=False)
    merged = fit_dmd(a, DT, None, stabilize=False)  # pairs across the restarts
    assert np.max(np.abs(good.A - A)) < 1e-11
    assert np.max(np.abs(merged.A - A)) > 1e-2


@pytest.fixture(scope="module")
def true_basis():
    return smooth_orthonormal_basis(small_grid(nx=7, ny=7, nz=5), r=R, seed=4)


def test_model_on_dataset_reproduces_discrete_map_and_generator(true_basis):
    G, beta, A, c = affine_system()
    a, t, segs = run_map(A, c)
    ds = dataset(true_basis, a, t)  # gaps between the runs
    m = DMDModel(n_modes=R, stabilize=False, max_substep_s=DT / 16).fit(ds)
    assert m.dt_ == pytest.approx(DT) and np.all(m.Q_ == 0)
    # the generator is similar to G (same eigenvalues) and exp(L dt) is the map in the POD frame
    np.testing.assert_allclose(
        np.sort_complex(np.linalg.eigvals(m.L_)), np.sort_complex(np.linalg.eigvals(G)), rtol=1e-8
    )
    g, P = to_pod_frame(m.basis_, true_basis)
    np.testing.assert_allclose(P @ G @ P.T, m.L_, atol=1e-9 * np.abs(G).max())
    # the ROM's RK4 map (16 substeps) reproduces every step of the data
    alpha = m.train_coeffs_
    pred = np.array([m.step(x, DT) for x in alpha[:-1]])
    inside = np.ones(len(alpha) - 1, bool)
    inside[[s.stop - 1 for s in segs[:-1]]] = False
    err = np.abs(pred - alpha[1:])[inside].max() / np.abs(alpha).max()
    assert err < 1e-7
    # the affine term: the fixed point of the model is the true fixed point in the POD frame
    a_star = -np.linalg.solve(G, beta)
    np.testing.assert_allclose(-np.linalg.solve(m.L_, m.b_), g(a_star), rtol=1e-7, atol=1e-9)


def test_stabilize_clips_growing_modes():
    G, _beta, A, c = affine_system(growth=1 / (20 * 3600))  # one growing pair
    a, _t, segs = run_map(A, c, scale=1.0)
    raw = fit_dmd(a, DT, segs, stabilize=False)
    assert np.max(np.abs(np.linalg.eigvals(scipy.linalg.expm(raw.L * DT)))) > 1.02  # exp(dt / 20 h)
    np.testing.assert_allclose(raw.A, A, atol=1e-9)
    st = fit_dmd(a, DT, segs, stabilize=True)
    assert st.n_stabilized == 2
    lam = np.linalg.eigvals(scipy.linalg.expm(st.L * DT))
    assert np.max(np.abs(lam)) <= 1 + 1e-9
    assert np.max(np.linalg.eigvals(st.L).real) <= 1e-12
    # the rotation frequencies are kept
    np.testing.assert_allclose(
        np.sort(np.abs(np.linalg.eigvals(st.L).imag)), np.sort(np.abs(np.linalg.eigvals(G).imag)), rtol=1e-8
    )


def test_stabilize_floors_vanishing_eigenvalues_for_rk4():
    """A mode killed in one step (lambda ~ 0) would give a generator too stiff for RK4."""
    rng = np.random.default_rng(2)
    A = np.diag([0.9, 1e-12, 0.5, 0.95])
    a = rng.standard_normal((40, R))
    a[1:] = a[:-1] @ A.T
    segs = [slice(0, 40)]
    fit = fit_dmd(a, DT, segs, affine=False, stabilize=True, max_substep_s=600.0)
    assert fit.n_stabilized == 1
    assert np.min(np.linalg.eigvals(fit.L).real) >= -2.5 / 600.0 - 1e-12


def test_affine_false_rank_and_bounded_forecasts(true_basis):
    _G, _beta, A, c = affine_system()
    a, t, _segs = run_map(A, c)
    ds = dataset(true_basis, a, t)
    m = DMDModel(n_modes=R, affine=False).fit(ds)
    assert np.all(m.b_ == 0)
    m2 = DMDModel(n_modes=R, rank=2).fit(ds)
    assert np.linalg.matrix_rank(m2.L_, tol=1e-12 * np.abs(m2.L_).max()) <= 2 and m2.dmd_.rank == 2
    for model in (m, m2, DMDModel(n_modes=R).fit(ds)):
        f = model.forecast(model.train_coeffs_[0], 3600.0, 300)
        assert np.all(np.isfinite(f)) and model.n_blowups_ == 0
    with pytest.raises(ValueError, match="rank=9"):
        DMDModel(n_modes=R, rank=9).fit(ds)


def test_nonuniform_sampling_rejected():
    t = np.array([0.0, 1.0, 2.0, 3.5, 4.5])
    with pytest.raises(ValueError, match="one sampling step"):
        sampling_step(t, [slice(0, 5)])
    assert sampling_step(np.array([0.0, 1.0, 2.0, 10.0, 11.0]), [slice(0, 3), slice(3, 5)]) == 1.0


@pytest.mark.parametrize(
    "kw, name",
    [
        ({"n_modes": 2.5}, "n_modes"),
        ({"energy": 0.0}, "energy"),
        ({"rank": 0}, "rank"),
        ({"rank": True}, "rank"),
        ({"affine": "yes"}, "affine"),
        ({"stabilize": 1}, "stabilize"),
        ({"max_substep_s": np.nan}, "max_substep_s"),
        ({"bound_factor": 0}, "bound_factor"),
    ],
)
def test_constructor_validation_names_parameter(kw, name):
    with pytest.raises(ValueError, match=name):
        DMDModel(**kw)
