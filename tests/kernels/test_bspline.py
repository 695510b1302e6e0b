"""romexp.kernels.bspline (numba) against scipy and the NumPy reference (tests/kernels/reference.py)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import BSpline

from kernels import reference as ref
from romexp.kernels import bspline


def knots(rng, k, n_inner):
    return np.ascontiguousarray(np.sort(np.r_[[0.0] * (k + 1), rng.uniform(0, 1, n_inner), [1.0] * (k + 1)]))


@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_basis_derivatives_match_scipy_and_the_reference(k):
    rng = np.random.default_rng(k)
    t = knots(rng, k, 6)
    nb = t.size - k - 1
    q = np.r_[rng.uniform(0, 1, 15), 0.0, 1.0, t[k + 2]]  # the ends and an inner knot
    first = np.empty(q.size, dtype=int)
    D = np.empty((3, q.size, k + 1))
    ders, ndu, left, right, a = (
        np.empty((3, k + 1)),
        np.empty((k + 1, k + 1)),
        np.empty(k + 1),
        np.empty(k + 1),
        np.empty((2, k + 1)),
    )
    for p in range(q.size):
        first[p] = bspline._basis_ders(t, k, q[p], 2, ders, ndu, left, right, a)
        D[:, p] = ders
    rfirst, rD = ref.basis_derivatives(t, k, q, 2)
    np.testing.assert_array_equal(first, rfirst)
    np.testing.assert_allclose(D, rD, rtol=1e-13, atol=1e-13 * np.abs(rD).max())
    for d in range(3):
        full = np.zeros((q.size, nb))
        for p in range(q.size):
            full[p, first[p] : first[p] + k + 1] = D[d, p]
        want = np.stack([BSpline(t, np.eye(nb)[i], k)(q, nu=d) for i in range(nb)], axis=1)
        np.testing.assert_allclose(full, want, atol=1e-9 * max(1.0, np.abs(want).max()))


@pytest.mark.parametrize(
    "degrees, shape, r1, n",
    [
        ((3, 3, 3), (9, 8, 7), 4, 30),
        ((2, 3, 1), (6, 7, 5), 1, 7),
        ((3, 2, 3), (12, 12, 6), 11, 72),
        ((1, 1, 1), (3, 4, 2), 2, 1),
    ],
)
def test_bspline_wind_matches_the_reference(degrees, shape, r1, n):
    rng = np.random.default_rng(sum(shape) + n)
    lo, hi = np.array([-2.0, 0.0, 1.0]), np.array([3.0, 5.0, 4.0])
    ts = [lo[d] + (hi[d] - lo[d]) * knots(rng, degrees[d], shape[d] - degrees[d] - 1) for d in range(3)]
    coef = rng.standard_normal(shape + (r1, 2))
    P = lo + (hi - lo) * rng.uniform(-0.2, 1.2, (n, 3))  # some outside the box
    if n >= 4:
        P[0, 0], P[1, 1], P[2, 2] = lo[0], hi[1], lo[2]  # on faces
        P[3] = [ts[0][degrees[0] + 1], ts[1][degrees[1] + 1], ts[2][degrees[2] + 1]]  # on inner knots
    E = np.column_stack([np.ones(n), rng.standard_normal((n, r1 - 1))])
    for order in (0, 1, 2):
        v, J, H = bspline.bspline_wind(
            P, lo, hi, E, ts[0], degrees[0], ts[1], degrees[1], ts[2], degrees[2], coef, order
        )
        rv, rJ, rH = ref.spline_wind(ts, degrees, coef, lo, hi, P, E, order)
        np.testing.assert_allclose(v, rv, rtol=0, atol=1e-13 * np.abs(rv).max())
        assert J.shape[0] == (n if order >= 1 else 0) and H.shape[0] == (n if order >= 2 else 0)
        if order >= 1:
            np.testing.assert_allclose(J, rJ, rtol=0, atol=1e-13 * np.abs(rJ).max())
        if order >= 2:
            np.testing.assert_allclose(H, rH, rtol=0, atol=1e-13 * np.abs(rH).max())
            assert np.any(H != 0)


def test_the_python_mode_runs_the_same_source():
    rng = np.random.default_rng(0)
    t = knots(rng, 3, 4)
    coef = rng.standard_normal((8, 8, 8, 3, 2))
    P, E = rng.uniform(0, 1, (3, 3)), rng.standard_normal((3, 3))
    args = (P, np.zeros(3), np.ones(3), E, t, 3, t, 3, t, 3, coef, 2)
    py = getattr(bspline.bspline_wind, "py_func", bspline.bspline_wind)
    for x, y in zip(py(*args), bspline.bspline_wind(*args)):
        np.testing.assert_allclose(x, y, rtol=1e-14, atol=1e-14 * np.abs(y).max())
