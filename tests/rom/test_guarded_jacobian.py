"""The EKF's Jacobian stays finite and exact when the ROM's guard acts (a blowing-up model)."""

import numpy as np

from romexp.rom.quadratic import QuadraticROM


class _ROM(QuadraticROM):
    def __init__(self, b, L, Q, bound):
        self.b_, self.L_, self.Q_ = map(np.asarray, (b, L, Q))
        self._set_bound(np.full((1, self.b_.size), bound / (self.bound_factor * np.sqrt(self.b_.size))))


def test_jacobian_of_the_scaled_back_map_matches_finite_differences():
    r = 3
    rng = np.random.default_rng(0)
    L = np.eye(r) / 600.0 + 1e-4 * rng.standard_normal((r, r))
    rom = _ROM(np.zeros(r), L, 1e-5 * rng.standard_normal((r, r, r)), bound=2.0)
    a = np.array([1.5, -0.8, 0.6])  # grows past the bound within the 600 s step
    out, J = rom.step_with_jacobian(a, 600.0)
    assert rom.n_blowups_ == 1 and np.isclose(np.linalg.norm(out), rom.bound_, rtol=1e-12)
    eps = 1e-6
    fd = np.column_stack([(rom.step(a + eps * e, 600.0) - rom.step(a - eps * e, 600.0)) / (2 * eps) for e in np.eye(r)])
    np.testing.assert_allclose(J, fd, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(J.T @ out, 0.0, atol=1e-8)  # no growth along the bound's normal


def test_overflow_gives_zero_state_and_zero_jacobian():
    r = 3
    rom = _ROM(np.zeros(r), np.zeros((r, r)), np.ones((r, r, r)), bound=10.0)
    with np.errstate(all="ignore"):
        out, J = rom.step_with_jacobian(np.full(r, 1e150), 600.0)
    assert rom.n_blowups_ == 1
    np.testing.assert_array_equal(out, 0.0)
    np.testing.assert_array_equal(J, 0.0)


def test_unguarded_step_keeps_the_plain_jacobian():
    r = 2
    L = np.array([[-1e-4, 2e-4], [-2e-4, -1e-4]])
    rom = _ROM(np.zeros(r), L, np.zeros((r, r, r)), bound=100.0)
    a = np.array([1.0, 2.0])
    out, J = rom.step_with_jacobian(a, 600.0)
    assert rom.n_blowups_ == 0
    np.testing.assert_allclose(J, rom.step_jacobian(a, 600.0), rtol=1e-14)
    np.testing.assert_allclose(out, rom.step(a, 600.0), rtol=1e-14)
