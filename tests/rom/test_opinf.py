"""Operator inference: exact recovery of a known quadratic system, segments, regularizer choice."""

import warnings

import numpy as np
import pytest

from helpers.known_quadratic import dataset, energy_preserving_system, integrate, scaled, segment_times, to_pod_frame
from helpers.known_quadratic import rhs as true_rhs
from helpers.models import small_grid, smooth_orthonormal_basis
from romexp.rom.derivatives import time_derivatives
from romexp.rom.layout import pack_quadratic, quadratic_features, unpack_quadratic
from romexp.rom.opinf import OpInf
from romexp.rom.regression import OperatorRegression, fit_operators
from romexp.rom.selection import forecast_error, select_regularizer

R = 4


def sym(Q):
    return 0.5 * (Q + np.transpose(Q, (0, 2, 1)))


def rel(x, y):
    return float(np.max(np.abs(x - y)) / np.max(np.abs(y)))


def segmented_run(dt, n_seg=8, span=1.0, seed=5):
    """Trajectories of the known system: n_seg runs of `span` time units from random states, with gaps."""
    b, L, Q = energy_preserving_system(r=R, seed=0)
    n = int(round(span / dt))
    a0 = 1.5 * np.random.default_rng(seed).standard_normal((n_seg, R))
    A = integrate(b, L, Q, a0, dt, n, substeps=2).reshape(-1, R)
    t = segment_times(n_seg, n + 1, dt)
    segs = [slice(i * (n + 1), (i + 1) * (n + 1)) for i in range(n_seg)]
    return (b, L, Q), A, t, segs


def test_quadratic_layout_roundtrip():
    rng = np.random.default_rng(0)
    Q = rng.standard_normal((R, R, R))  # not symmetric in (i, j)
    H = pack_quadratic(Q)
    assert H.shape == (R, R * (R + 1) // 2)
    Qs = unpack_quadratic(H, R)
    np.testing.assert_allclose(Qs, sym(Q), atol=1e-15)
    a = rng.standard_normal((5, R))
    np.testing.assert_allclose(quadratic_features(a) @ H.T, np.einsum("kij,ni,nj->nk", Q, a, a), atol=1e-12)


def test_fit_operators_exact_with_exact_derivatives():
    """Regression and the symmetric write-back: exact rates give the operators to round-off."""
    (b, L, Q), A, _, _ = segmented_run(dt=0.02)
    bb, LL, QQ = fit_operators(A, true_rhs(b, L, Q, A), reg=1e-14)
    assert rel(bb, b) < 1e-9 and rel(LL, L) < 1e-9 and rel(QQ, sym(Q)) < 1e-9
    np.testing.assert_array_equal(QQ, np.transpose(QQ, (0, 2, 1)))


def test_fit_operators_recovers_system_from_segmented_trajectories_second_order():
    """Finite-difference rates inside 8 separated segments: recovery error ~ dt^2 (here < 5e-5)."""
    errs = []
    for dt in (2e-3, 1e-3):
        (b, L, Q), A, t, segs = segmented_run(dt)
        a, adot = time_derivatives(A, t, segs)
        bb, LL, QQ = fit_operators(a, adot, reg=1e-12)
        errs.append(max(rel(bb, b), rel(LL, L), rel(QQ, sym(Q))))
    assert errs[1] < 5e-5
    assert 3.0 < errs[0] / errs[1] < 5.0  # second order: halving dt quarters it


def test_merging_segments_breaks_the_fit():
    (b, L, Q), A, t, _segs = segmented_run(dt=2e-3)
    a, adot = time_derivatives(A, t, None)  # differences across the gaps
    bb, LL, QQ = fit_operators(a, adot, reg=1e-12)
    assert max(rel(bb, b), rel(LL, L), rel(QQ, sym(Q))) > 1e-2


def test_tikhonov_pulls_toward_prior_and_reg_is_scale_free():
    (_b, _L, _Q), A, t, segs = segmented_run(dt=4e-3, n_seg=3)
    a, adot = time_derivatives(A, t, segs)
    prior = (np.zeros(R), -np.eye(R), np.zeros((R, R, R)))
    reg = OperatorRegression(a, adot, prior)
    far = reg.solve(1e8)
    np.testing.assert_allclose(far[1], -np.eye(R), atol=1e-6)
    np.testing.assert_array_equal(reg.solve(np.inf)[1], -np.eye(R))
    # scale invariance: a -> 10 a, t -> 3 t changes units only; reg means the same
    s, T = 10.0, 3.0
    b1, L1, Q1 = fit_operators(a, adot, reg=1e-3)
    b2, L2, Q2 = fit_operators(s * a, s * adot / T, reg=1e-3)
    np.testing.assert_allclose(b2, b1 * s / T, rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(L2, L1 / T, rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(Q2, Q1 / (s * T), rtol=1e-8, atol=1e-12)


# ------------------------------------------------------------------------------------------
# the flow model on datasets: snapshots ubar + Phi a(t) with a(t) from the known system
# ------------------------------------------------------------------------------------------
T0, U0 = 3 * 3600.0, 5.0  # 3 h, 5 m/s


@pytest.fixture(scope="module")
def true_basis():
    return smooth_orthonormal_basis(small_grid(nx=7, ny=7, nz=5), r=R, seed=2)


def physical_run(dt_nd=5e-3, n_seg=4, span=0.5, seed=5):
    """~400 snapshots (POD's eigen-problem is m x m: keep m small)."""
    (b, L, Q), A, t, segs = segmented_run(dt_nd, n_seg, span, seed)
    return scaled(b, L, Q, T0, U0), U0 * A, T0 * t, segs


def pod_rhs_error(model, true_basis, ops, A):
    """Relative RMS of model.rhs against the true rates mapped into the model's POD frame."""
    g, P = to_pod_frame(model.basis_, true_basis)
    alpha = g(A)
    want = true_rhs(*ops, A) @ P.T
    got = np.array([model.rhs(x) for x in alpha])
    return float(np.linalg.norm(got - want) / np.linalg.norm(want))


def test_opinf_dataset_with_gaps_is_exact_and_merging_is_wrong(true_basis):
    ops, A, t, segs = physical_run()
    ds = dataset(true_basis, A, t)  # gaps in time -> segments
    m = OpInf(n_modes=R, regularizers=[1e-12]).fit(ds)
    err = pod_rhs_error(m, true_basis, ops, A)
    assert err < 5e-4
    merged = dataset(true_basis, A, np.arange(t.size) * (t[1] - t[0]))  # same snapshots, no gaps
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # its validation forecasts may blow up
        err_merged = pod_rhs_error(OpInf(n_modes=R, regularizers=[1e-12]).fit(merged), true_basis, ops, A)
    assert err_merged > 50 * err
    # the same independent runs marked only by the 'segment' coordinate
    seg_ids = np.concatenate([np.full(s.stop - s.start, i) for i, s in enumerate(segs)])
    marked = dataset(true_basis, A, np.arange(t.size) * (t[1] - t[0]), segment_ids=seg_ids)
    assert pod_rhs_error(OpInf(n_modes=R, regularizers=[1e-12]).fit(marked), true_basis, ops, A) < 5e-4


def test_regularizer_chosen_on_holdout_and_forecasts_bounded(true_basis):
    _ops, A, t, _segs = physical_run(dt_nd=8e-3, n_seg=4, span=1.0)
    rng = np.random.default_rng(3)
    ds = dataset(true_basis, A + 0.003 * U0 * rng.standard_normal(A.shape), t)  # noisy snapshots
    grid = [1e-10, 1e-6, 1e-3, 1.0, 1e3]
    m = OpInf(n_modes=R, regularizers=grid, holdout_frac=0.25).fit(ds)
    assert m.validation_ == "holdout" and set(m.validation_errors_) == set(grid)
    finite = {k: v for k, v in m.validation_errors_.items() if np.isfinite(v)}
    assert m.reg_ == min(finite, key=finite.get)
    assert m.validation_errors_[1e3] > m.validation_errors_[m.reg_]  # shrunk to ~0 is worse
    assert m.Q_.shape == (R, R, R) and m.train_coeffs_.shape == (t.size, R)
    f = m.forecast(m.train_coeffs_[0], 1800.0, 400)  # 200 h
    assert np.all(np.isfinite(f)) and np.max(np.linalg.norm(f, axis=1)) <= m.bound_
    assert m.n_blowups_ == 0


def test_forecast_error_flags_unbounded_models_and_selection_skips_them():
    (b, L, Q), A, t, segs = segmented_run(dt=4e-3, n_seg=3)
    hold = [slice(s.stop - 50, s.stop) for s in segs]
    assert forecast_error(b, L, Q, A, t, hold, A, max_substep_s=1e-3) < 1e-6
    boom = (np.zeros(R), 50.0 * np.eye(R), np.zeros((R, R, R)))
    assert forecast_error(*boom, A, t, hold, A, max_substep_s=1e-3) == np.inf
    sel = select_regularizer(A, t, segs, [np.inf, 1e-10], 0.2, prior=boom, max_substep_s=1e-3)
    assert sel.best == 1e-10 and sel.errors[np.inf] == np.inf and sel.bounded
    with pytest.warns(RuntimeWarning, match="bounded"):
        sel = select_regularizer(A, t, segs, [np.inf], 0.2, prior=boom, max_substep_s=1e-3)
    assert sel.best == np.inf and not sel.bounded


def test_in_sample_validation_when_segments_too_short(true_basis):
    _ops, A, t, _segs = physical_run(dt_nd=0.01, n_seg=2, span=0.2)
    m = OpInf(n_modes=R, regularizers=[1e-8, 1e-4], holdout_frac=0.0).fit(dataset(true_basis, A, t))
    assert m.validation_ == "in-sample" and m.reg_ in (1e-8, 1e-4)


@pytest.mark.parametrize(
    "kw, name",
    [
        ({"n_modes": 0}, "n_modes"),
        ({"energy": 1.5}, "energy"),
        ({"regularizers": []}, "regularizers"),
        ({"regularizers": [1e-3, -1]}, "regularizers"),
        ({"regularizers": [np.inf]}, "regularizers"),
        ({"holdout_frac": 1.0}, "holdout_frac"),
        ({"max_substep_s": 0}, "max_substep_s"),
        ({"bound_factor": -1}, "bound_factor"),
    ],
)
def test_constructor_validation_names_parameter(kw, name):
    with pytest.raises(ValueError, match=name):
        OpInf(**kw)


@pytest.mark.parametrize("name", ["pod_opinf", "pod_dmd", "pod_galerkin_calibrated"])
def test_configs_list_every_parameter_with_its_default(name):
    import inspect
    from pathlib import Path

    from hydra.utils import get_class, instantiate
    from omegaconf import OmegaConf

    conf = Path(__file__).resolve().parents[2] / "romexp" / "conf" / "flow_model"
    cfg = OmegaConf.to_container(OmegaConf.load(conf / f"{name}.yaml"))
    cls = get_class(cfg.pop("_target_"))
    defaults = {k: p.default for k, p in inspect.signature(cls).parameters.items()}
    assert set(cfg) == set(defaults)
    for k, v in cfg.items():
        assert (list(v) if isinstance(v, list) else v) == (
            list(defaults[k]) if isinstance(defaults[k], tuple) else defaults[k]
        ), k
    assert cfg["n_modes"] == OmegaConf.load(conf / "pod_galerkin.yaml")["n_modes"]
    instantiate(OmegaConf.load(conf / f"{name}.yaml"), _convert_="all")
