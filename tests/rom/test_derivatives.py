"""Time derivatives inside segments: exact for quadratics in time, never across a segment."""

import numpy as np
import pytest

from romexp.rom.derivatives import time_derivatives


def quad_traj(t, c0, c1, c2):
    return c0 + c1 * t[:, None] + c2 * t[:, None] ** 2, c1 + 2 * c2 * t[:, None]


def test_exact_for_quadratics_uniform_and_nonuniform_including_ends():
    rng = np.random.default_rng(0)
    c0, c1, c2 = rng.standard_normal((3, 1, 3))
    for t in (np.linspace(0, 5, 11), np.cumsum(rng.uniform(0.1, 1.0, 15))):
        a, da = quad_traj(t, c0, c1, c2)
        a_s, da_s = time_derivatives(a, t)
        np.testing.assert_array_equal(a_s, a)
        np.testing.assert_allclose(da_s, da, rtol=0, atol=1e-11)


def test_each_segment_differentiated_on_its_own():
    """Two independent quadratics stacked in time: exact per segment, wrong if merged."""
    rng = np.random.default_rng(1)
    t1, t2 = np.arange(8) * 0.5, 10.0 + np.arange(6) * 0.5
    a1, d1 = quad_traj(t1, *rng.standard_normal((3, 1, 2)))
    a2, d2 = quad_traj(t2, *rng.standard_normal((3, 1, 2)))
    a, t = np.concatenate([a1, a2]), np.concatenate([t1, t2])
    segs = [slice(0, 8), slice(8, 14)]
    _a_s, da_s, idx = time_derivatives(a, t, segs, return_index=True)
    np.testing.assert_allclose(da_s, np.concatenate([d1, d2]), atol=1e-11)
    np.testing.assert_array_equal(idx, np.arange(14))
    _, da_merged = time_derivatives(a, t)
    assert np.max(np.abs(da_merged - np.concatenate([d1, d2]))) > 1e-2


def test_short_segments_skipped_and_shapes():
    t = np.arange(10.0)
    a = np.column_stack([t**2, -t])
    segs = [slice(0, 2), slice(2, 5), slice(5, 6), slice(6, 10)]
    a_s, da_s, idx = time_derivatives(a, t, segs, return_index=True)
    assert a_s.shape == da_s.shape == (7, 2)
    np.testing.assert_array_equal(idx, [2, 3, 4, 6, 7, 8, 9])
    np.testing.assert_allclose(da_s[:, 0], 2 * t[idx], atol=1e-12)
    np.testing.assert_allclose(da_s[:, 1], -1.0, atol=1e-12)
    a_s, da_s = time_derivatives(a, t, [slice(0, 2)])
    assert a_s.shape == (0, 2)
    a_s, _ = time_derivatives(a[:, 0], t)  # 1-D trajectory is one mode
    assert a_s.shape == (10, 1)


def test_argument_errors():
    t = np.arange(5.0)
    with pytest.raises(ValueError, match="t has shape"):
        time_derivatives(np.zeros((5, 2)), t[:4])
    with pytest.raises(ValueError, match="strictly"):
        time_derivatives(np.zeros((5, 2)), t[::-1])
    with pytest.raises(ValueError, match="min_samples"):
        time_derivatives(np.zeros((5, 2)), t, min_samples=2)
    with pytest.raises(ValueError, match="beyond"):
        time_derivatives(np.zeros((5, 2)), t, [slice(0, 9)])
