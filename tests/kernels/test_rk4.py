"""romexp.kernels.rk4 (numba) against the NumPy reference (tests/kernels/reference.py)."""

from __future__ import annotations

import numpy as np
import pytest

from kernels import reference as ref
from romexp.kernels import rk4


def operators(r, seed):
    """Damped rotations (hours) and a quadratic term of comparable size at |a| ~ 10 m/s."""
    rng = np.random.default_rng(seed)
    K = rng.standard_normal((r, r))
    L = -np.eye(r) / 7200.0 + 3e-4 * (K - K.T) + 3e-5 * rng.standard_normal((r, r))
    Q = 3e-6 * rng.standard_normal((r, r, r))
    Qs = 0.5 * (Q + Q.transpose(0, 2, 1))
    b = 1e-4 * rng.standard_normal(r)
    a0 = 10.0 * rng.standard_normal(r)
    return b, L, Qs, a0


def kernel_ops(b, L, Qs):
    r = b.size
    return b, rk4.fused_operator(L, Qs), L, np.ascontiguousarray(Qs.reshape(r, r * r))


@pytest.mark.parametrize(
    "r, n, nsub, h", [(1, 5, 1, 600.0), (3, 40, 2, 300.0), (7, 72, 1, 600.0), (10, 5, 3, -200.0), (12, 3, 1, 0.0)]
)
def test_forecast_and_step_jacobian_match_the_reference(r, n, nsub, h):
    b, L, Qs, a0 = operators(r, seed=r)
    kb, M, kL, kQ = kernel_ops(b, L, Qs)
    got, blow = rk4.quad_forecast(kb, M, a0, n, nsub, h, 1e6)
    want, wblow = ref.forecast(b, L, Qs, a0, n, nsub, h, 1e6)
    assert got.shape == (n + 1, r) and blow == wblow == 0
    scale = np.abs(want).max()
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-13 * scale)
    if h != 0.0:
        assert np.abs(got[-1] - a0).max() > 1e-3 * scale  # the dynamics moved the state
    a1, J = rk4.quad_step_jacobian(kb, M, kL, kQ, a0, nsub, h)
    wa1, wJ = ref.step_with_jacobian(b, L, Qs, a0, nsub, h)
    np.testing.assert_allclose(a1, wa1, rtol=0, atol=1e-13 * np.abs(wa1).max())
    np.testing.assert_allclose(J, wJ, rtol=0, atol=1e-13 * np.abs(wJ).max())
    np.testing.assert_allclose(a1, got[1], rtol=0, atol=1e-13 * scale)  # one step, two kernels


def test_step_jacobian_is_the_derivative_of_the_step():
    b, L, Qs, a0 = operators(6, seed=3)
    kb, M, kL, kQ = kernel_ops(b, L, Qs)
    _, J = rk4.quad_step_jacobian(kb, M, kL, kQ, a0, 3, 1200.0)
    eps = 1e-4
    fd = np.empty((6, 6))
    for j in range(6):
        e = np.zeros(6)
        e[j] = eps
        fd[:, j] = (
            rk4.quad_forecast(kb, M, a0 + e, 1, 3, 1200.0, 1e9)[0][1]
            - rk4.quad_forecast(kb, M, a0 - e, 1, 3, 1200.0, 1e9)[0][1]
        ) / (2 * eps)
    np.testing.assert_allclose(J, fd, rtol=0, atol=1e-7 * np.abs(fd).max())
    assert not np.allclose(J, np.eye(6), atol=1e-2)


def test_fused_operator_reproduces_the_full_quadratic_sum():
    b, L, Qs, _ = operators(5, seed=9)
    M = rk4.fused_operator(L, Qs)
    a = np.random.default_rng(1).standard_normal(5) * 10
    iu, ju = np.triu_indices(5)
    z = np.r_[a, a[iu] * a[ju]]
    np.testing.assert_allclose(b + M @ z, ref.rhs(b, L, Qs, a), rtol=1e-13)


@pytest.mark.parametrize(
    "a, bound",
    [
        ([3.0, 4.0, 0.0], 10.0),
        ([30.0, 40.0, 0.0], 5.0),
        ([np.nan, 1.0, 0.0], 5.0),
        ([np.inf, 1.0, 0.0], 5.0),
        ([0.0, 0.0, 0.0], 5.0),
        ([-1e-3, 0.0, 2e-3], 1e-3),
    ],
)
def test_guard_matches_the_reference(a, bound):
    a = np.array(a, float)
    want, code = ref.guard(a.copy(), bound)
    got = a.copy()
    assert rk4.guard(got, bound) == code
    np.testing.assert_allclose(got, want, rtol=1e-14, atol=0)


def test_guard_scales_a_state_whose_squares_overflow():
    got = np.array([1e200, -1e200, 0.0])
    assert rk4.guard(got, 5.0) == 1
    np.testing.assert_allclose(got, [5.0 / np.sqrt(2), -5.0 / np.sqrt(2), 0.0], rtol=1e-14)


def test_forecast_guard_counts_blowups_as_the_reference():
    r = 3  # a grows like exp(t / 600 s): leaves the bound 50 within the forecast
    b, L, Qs = np.zeros(r), np.eye(r) / 600.0, np.zeros((r, r, r))
    kb, M, _, _ = kernel_ops(b, L, Qs)
    a0 = np.array([1.0, 2.0, 2.0])
    got, blow = rk4.quad_forecast(kb, M, a0, 6, 2, 300.0, 50.0)
    want, wblow = ref.forecast(b, L, Qs, a0, 6, 2, 300.0, 50.0)
    np.testing.assert_allclose(got, want, rtol=1e-13)
    assert blow == wblow > 0 and np.max(np.linalg.norm(got, axis=1)) <= 50.0 * (1 + 1e-12)
    got, blow = rk4.quad_forecast(kb, M, np.array([np.nan, 0.0, 0.0]), 2, 1, 600.0, 50.0)
    np.testing.assert_array_equal(got[1:], 0.0)
    assert blow == 1  # reset to 0 once; 0 is a fixed point


def test_the_python_mode_runs_the_same_source():
    """numba's pure-Python mode (ROMEXP_NUMBA=0 / NUMBA_DISABLE_JIT=1) runs ``py_func``."""
    b, L, Qs, a0 = operators(4, seed=5)
    kb, M, _kL, _kQ = kernel_ops(b, L, Qs)
    py = getattr(rk4.quad_forecast, "py_func", rk4.quad_forecast)
    np.testing.assert_allclose(
        py(kb, M, a0, 3, 2, 600.0, 1e6)[0], rk4.quad_forecast(kb, M, a0, 3, 2, 600.0, 1e6)[0], rtol=1e-14, atol=0
    )


def test_linear_model_takes_the_short_operator_with_the_same_numbers():
    """Qs = 0 (an AR(1) error model): M = L alone and no quadratic columns, and the forecast and
    the Jacobian equal those of the full fused operator with its zero columns, bit for bit, and the
    NumPy reference."""
    r = 9
    b, L, _, a0 = operators(r, seed=5)
    Qs = np.zeros((r, r, r))
    M = rk4.fused_operator(L, Qs)
    assert M.shape == (r, r)
    full = np.ascontiguousarray(np.hstack([L, np.zeros((r, r * (r + 1) // 2))]))
    short = rk4.quad_forecast(b, M, a0, 30, 2, 300.0, 1e6)[0]
    np.testing.assert_array_equal(short, rk4.quad_forecast(b, full, a0, 30, 2, 300.0, 1e6)[0])
    np.testing.assert_allclose(short, ref.forecast(b, L, Qs, a0, 30, 2, 300.0, 1e6)[0], rtol=0, atol=1e-12)
    a1, J = rk4.quad_step_jacobian(b, M, L, np.zeros((r, 0)), a0, 2, 300.0)
    fa1, fJ = rk4.quad_step_jacobian(b, full, L, np.zeros((r, r * r)), a0, 2, 300.0)
    np.testing.assert_array_equal(a1, fa1)
    np.testing.assert_array_equal(J, fJ)
    wa1, wJ = ref.step_with_jacobian(b, L, Qs, a0, 2, 300.0)
    np.testing.assert_allclose(a1, wa1, rtol=0, atol=1e-13 * np.abs(wa1).max())
    np.testing.assert_allclose(J, wJ, rtol=0, atol=1e-13 * np.abs(wJ).max())
