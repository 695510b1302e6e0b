"""QuadraticROM: analytic RHS Jacobian and exact RK4 step Jacobian against finite differences; the
numba RK4 against the NumPy reference (tests/kernels/reference.py)."""

from __future__ import annotations

import numpy as np
import pytest

from kernels import reference as ref
from romexp.rom.quadratic import QuadraticROM, quadratic_jacobian, quadratic_rhs


class GivenROM(QuadraticROM):
    def __init__(self, b, L, Q, max_substep_s=600.0, bound=1e3):
        self.b_, self.L_, self.Q_ = b, L, Q
        self.max_substep_s = max_substep_s
        self._set_bound(np.full((1, b.size), bound / (self.bound_factor * np.sqrt(b.size))))


def random_rom(r=6, seed=0, max_substep_s=600.0) -> GivenROM:
    """Damped rotations (time scales of hours) with a quadratic term of comparable size at |a| ~ 10 m/s."""
    rng = np.random.default_rng(seed)
    K = rng.standard_normal((r, r))
    L = -np.eye(r) / 7200.0 + 3e-4 * (K - K.T) + 3e-5 * rng.standard_normal((r, r))
    Q = 3e-6 * rng.standard_normal((r, r, r))  # not symmetric in (i, j): the ROM symmetrizes
    b = 1e-4 * rng.standard_normal(r)
    return GivenROM(b, L, Q, max_substep_s=max_substep_s)


def central_jacobian(f, a, eps):
    J = np.empty((f(a).size, a.size))
    for j in range(a.size):
        e = np.zeros_like(a)
        e[j] = eps
        J[:, j] = (f(a + e) - f(a - e)) / (2 * eps)
    return J


def test_rhs_matches_module_functions_with_unsymmetrized_Q():
    rom = random_rom()
    a = np.random.default_rng(1).standard_normal(6) * 10
    np.testing.assert_allclose(rom.rhs(a), quadratic_rhs(rom.b_, rom.L_, rom.Q_, a), rtol=1e-12)
    np.testing.assert_allclose(rom.rhs_jacobian(a), quadratic_jacobian(rom.L_, rom.Q_, a), rtol=1e-12, atol=1e-18)


def test_rhs_jacobian_matches_central_differences():
    rom = random_rom(seed=2)
    a = np.random.default_rng(2).standard_normal(6) * 10
    J_fd = central_jacobian(rom.rhs, a, 1e-3)  # exact for a quadratic up to round-off
    np.testing.assert_allclose(rom.rhs_jacobian(a), J_fd, rtol=0, atol=1e-9 * np.abs(J_fd).max())


@pytest.mark.parametrize("dt, max_sub", [(600.0, 600.0), (3600.0, 600.0), (3600.0, 1000.0), (-1800.0, 600.0)])
def test_step_jacobian_matches_central_differences(dt, max_sub):
    rom = random_rom(seed=3, max_substep_s=max_sub)
    a = np.random.default_rng(3).standard_normal(6) * 10
    n, h = rom._substeps(dt)
    assert n == int(np.ceil(abs(dt) / max_sub)) and np.isclose(n * h, dt)
    J = rom.step_jacobian(a, dt)
    J_fd = central_jacobian(lambda x: rom.step(x, dt), a, 1e-4)
    np.testing.assert_allclose(J, J_fd, rtol=0, atol=1e-7 * np.abs(J_fd).max())
    a1, J1 = rom.step_with_jacobian(a, dt)
    np.testing.assert_allclose(a1, rom.step(a, dt), rtol=1e-14)
    np.testing.assert_allclose(J1, J, rtol=1e-14)
    assert rom.n_blowups_ == 0
    assert not np.allclose(J, np.eye(6), atol=1e-3)  # the dynamics are not trivial over dt


def test_substeps_compose_and_rk4_is_fourth_order():
    rom = random_rom(seed=4)
    a = np.random.default_rng(4).standard_normal(6) * 10
    # one 3600 s step = 6 RK4 substeps of 600 s = six 600 s steps
    np.testing.assert_allclose(rom.step(a, 3600.0), rom.forecast(a, 600.0, 6)[-1], rtol=1e-13)
    # halving the substep reduces the error ~16x (reference: very fine substeps)
    ref = GivenROM(rom.b_, rom.L_, rom.Q_, max_substep_s=5.0).step(a, 3600.0)
    e1 = np.linalg.norm(GivenROM(rom.b_, rom.L_, rom.Q_, max_substep_s=300.0).step(a, 3600.0) - ref)
    e2 = np.linalg.norm(GivenROM(rom.b_, rom.L_, rom.Q_, max_substep_s=150.0).step(a, 3600.0) - ref)
    assert 10.0 < e1 / e2 < 24.0


def test_guard_bounds_blowups_and_counts_them():
    r = 3
    rom = GivenROM(np.zeros(r), np.zeros((r, r)), np.zeros((r, r, r)), bound=5.0)
    assert rom.bound_ == pytest.approx(5.0)
    out = rom.step(np.array([30.0, 40.0, 0.0]), 60.0)
    np.testing.assert_allclose(out, [3.0, 4.0, 0.0])
    assert rom.n_blowups_ == 1
    np.testing.assert_array_equal(rom.step(np.array([np.nan, 1.0, 0.0]), 60.0), np.zeros(r))
    assert rom.n_blowups_ == 2
    f = rom.forecast(np.array([1.0, 2.0, 2.0]), 60.0, 3)
    assert f.shape == (4, r) and rom.n_blowups_ == 2


def reference_forecast(rom, a0, dt, n):
    n_sub, h = ref.substeps(dt, rom.max_substep_s)
    return ref.forecast(rom.b_, rom.L_, rom._Qsym, np.asarray(a0, float), n, n_sub, h, rom.bound_)


def test_forecast_and_step_match_the_numpy_reference():
    for max_sub in (600.0, 250.0):
        rom = random_rom(max_substep_s=max_sub)
        a0 = np.random.default_rng(4).standard_normal(6) * 10
        for dt, n in ((600.0, 72), (900.0, 5), (3600.0, 1)):
            fast = rom.forecast(a0, dt, n)
            want, blowups = reference_forecast(rom, a0, dt, n)
            assert fast.shape == (n + 1, 6) and blowups == 0
            np.testing.assert_allclose(fast, want, rtol=0, atol=1e-12 * np.abs(want).max())
            np.testing.assert_allclose(rom.step(a0, dt), want[1], rtol=0, atol=1e-12 * np.abs(want).max())
    assert rom.n_blowups_ == 0
    assert rom.forecast(a0, 600.0, 0).shape == (1, 6)
    rows = np.tile(a0, (2, 1))[:, ::-1]  # a strided view: the same numbers as a contiguous copy
    np.testing.assert_array_equal(rom.forecast(rows[0], 600.0, 3), rom.forecast(rows[0].copy(), 600.0, 3))


def test_forecast_guard_matches_the_reference():
    r = 3
    # a = 1 grows like exp(t / 600 s): leaves the bound within the forecast
    rom = GivenROM(np.zeros(r), np.eye(r) / 600.0, np.zeros((r, r, r)), bound=50.0)
    f = rom.forecast(np.array([1.0, 2.0, 2.0]), 600.0, 6)
    want, blowups = reference_forecast(rom, [1.0, 2.0, 2.0], 600.0, 6)
    np.testing.assert_allclose(f, want, rtol=1e-12)
    assert np.max(np.linalg.norm(f, axis=1)) <= 50.0 + 1e-9
    assert rom.n_blowups_ == blowups > 0
    nan = rom.forecast(np.array([np.nan, 0.0, 0.0]), 600.0, 2)  # non-finite start: reset by the guard
    np.testing.assert_array_equal(nan[1:], 0.0)


def test_refit_operators_are_honoured():
    rom = random_rom()
    a0 = np.ones(6)
    first = rom.forecast(a0, 600.0, 4)
    rom.L_ = rom.L_ * 2.0  # new operators: the kernels' cached operators must be rebuilt
    rom._set_bound(np.full((1, 6), 1e3))
    np.testing.assert_allclose(rom.forecast(a0, 600.0, 4), reference_forecast(rom, a0, 600.0, 4)[0], rtol=1e-12)
    assert not np.allclose(first, rom.forecast(a0, 600.0, 4))
    a1, J = rom.step_with_jacobian(a0, 600.0)
    wa1, wJ = ref.step_with_jacobian(rom.b_, rom.L_, rom._Qsym, a0, 1, 600.0)
    np.testing.assert_allclose(a1, wa1, rtol=1e-12)
    np.testing.assert_allclose(J, wJ, rtol=0, atol=1e-12 * np.abs(wJ).max())
