"""Backward DP over (pressure, y, x) with three actions: against a second implementation and analytic cases."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import RegularGridInterpolator

from romexp.planners.pressure_dp import (
    backward_values,
    grid_wind,
    interp_matrix,
    q_values,
    stage_step,
    terminal_value,
)


def _axes(K=5, n=9, h=20e3):
    pg = np.linspace(6000.0, 10000.0, K)
    xg = (np.arange(n) - n // 2) * h
    return pg, xg.copy(), xg.copy()


def test_grid_wind_is_multilinear_interpolation():
    rng = np.random.default_rng(0)
    ft, fp, fy, fx = (
        np.arange(4) * 3600.0,
        np.linspace(5e3, 12e3, 5),
        np.linspace(-1e6, 1e6, 7),
        np.linspace(-1e6, 1e6, 6),
    )
    F = rng.normal(size=(4, 5, 7, 6, 2))
    tq, pq = np.array([0.0, 1234.0, 9000.0]), np.linspace(5500, 11000, 4)
    yq, xq = np.linspace(-9e5, 9e5, 5), np.linspace(-8e5, 8e5, 3)
    got = grid_wind(F, interp_matrix(ft, tq), interp_matrix(fp, pq), interp_matrix(fy, yq), interp_matrix(fx, xq))
    T, P, Y, X = np.meshgrid(tq, pq, yq, xq, indexing="ij")
    pts = np.stack([T, P, Y, X], axis=-1)
    for c in range(2):
        ref = RegularGridInterpolator((ft, fp, fy, fx), F[..., c])(pts)
        np.testing.assert_allclose(got[..., c], ref, rtol=0, atol=1e-12)


def test_interp_matrix_clamps_like_clipping():
    ax = np.array([0.0, 1.0, 3.0])
    M = interp_matrix(ax, np.array([-5.0, 0.5, 2.0, 9.0]))
    np.testing.assert_allclose(M @ ax, [0.0, 0.5, 2.0, 3.0])
    np.testing.assert_allclose(M.sum(axis=1), 1.0)


def _stage_reference(Vn, W, up, down, pg, yg, xg, p_ceil, dt, R, eps):
    """The same Bellman operator written with SciPy's interpolators, node by node."""
    Vi = RegularGridInterpolator((pg, yg, xg), Vn)
    K, ny, nx = Vn.shape
    out = np.empty_like(Vn)
    top = max(pg[0], p_ceil)

    def outside(d):
        return float(d > R) + eps * max(d - R, 0.0) / R

    for k in range(K):
        for j in range(ny):
            for i in range(nx):
                x, y, p = xg[i], yg[j], pg[k]
                vals = []
                for p1 in (min(p + down[k] * dt, pg[-1]), p, max(p - up[k] * dt, top) if p > top else p):
                    pm = 0.5 * (p + p1)
                    w = np.array([np.interp(pm, pg, W[:, j, i, c]) for c in range(2)])
                    x1, y1 = x + w[0] * dt, y + w[1] * dt
                    q = (np.clip(p1, pg[0], pg[-1]), np.clip(y1, yg[0], yg[-1]), np.clip(x1, xg[0], xg[-1]))
                    c = 0.5 * dt / 3600 * (outside(np.hypot(x, y)) + outside(np.hypot(x1, y1)))
                    vals.append(c + float(Vi(q)))
                out[k, j, i] = min(vals)
    return out


def test_stage_step_matches_a_scipy_reference():
    rng = np.random.default_rng(1)
    pg, yg, xg = _axes()
    K, n = pg.size, xg.size
    Vn = rng.uniform(0, 5, size=(K, n, n))
    W = rng.normal(0, 15, size=(K, n, n, 2))
    up, down = rng.uniform(0.2, 0.8, K), rng.uniform(0.05, 0.8, K)
    out, pol = np.empty_like(Vn), np.empty(Vn.shape, np.int8)
    args = (pg, yg, xg, 7000.0, 900.0, 50e3, 0.05)
    stage_step(Vn, W, up, down, *args, out, pol)
    ref = _stage_reference(Vn, W, up, down, *args)
    np.testing.assert_allclose(out, ref, atol=1e-10)
    assert set(np.unique(pol)) <= {0, 1, 2}


def test_still_air_value_is_hours_outside_plus_terminal():
    pg, yg, xg = _axes(K=3, n=11)
    S, dt, R = 8, 900.0, 50e3
    V_T = terminal_value(xg, yg, pg.size, R, 5.0)
    V, _ = backward_values(
        lambda s: np.zeros((pg.size, yg.size, xg.size, 2)),
        lambda s: (np.full(pg.size, 0.5), np.full(pg.size, 0.5)),
        S, V_T, pg, yg, xg, dt, R, eps=0.0,
    )  # fmt: skip
    d = np.hypot(xg[None, :], yg[:, None])
    expected = np.where(d > R, S * dt / 3600.0, 0.0) + V_T[0]
    np.testing.assert_allclose(V[0, 1], expected, atol=1e-5)
    np.testing.assert_allclose(terminal_value(xg, yg, 1, R, 5.0)[0, 0, 0], (np.hypot(xg[0], yg[0]) - R) / 5.0 / 3600)


def test_dp_takes_the_layer_that_blows_home():
    """Balloon 100 km east of the station; the low (high-pressure) layer blows west at 10 m/s, the
    rest east: the policy goes down, and the value equals the hand-computed time to arrive."""
    pg, yg, xg = _axes(K=5, n=21, h=10e3)
    W = np.zeros((pg.size, yg.size, xg.size, 2))
    W[:, :, :, 0] = 10.0
    W[-1, :, :, 0] = -10.0
    S, dt, R = 24, 900.0, 50e3
    V, pol = backward_values(
        lambda s: W,
        lambda s: (np.full(pg.size, 10.0), np.full(pg.size, 10.0)),  # one stage reaches any level
        S, np.zeros((pg.size, yg.size, xg.size)), pg, yg, xg, dt, R, eps=0.0,
    )  # fmt: skip
    j, i = yg.size // 2, np.searchsorted(xg, 100e3)
    assert pol[0, j, i] == 0  # down: to the westward layer
    assert pol[-1, j, i] == 1  # already in it: stay
    # from the low layer: 50 km to go at 10 m/s -> the boundary in 5000 s; the trapezoid counts the
    # stages before it fully and the stage crossing it by half
    n_full = int(50e3 // (10.0 * dt))
    assert V[0, -1, j, i] == pytest.approx((n_full + 0.5) * dt / 3600, abs=0.13)


def test_q_values_agree_with_the_stage_kernel_at_nodes():
    rng = np.random.default_rng(2)
    pg, yg, xg = _axes()
    K, n = pg.size, xg.size
    Vn = rng.uniform(0, 5, size=(K, n, n))
    W = np.broadcast_to(rng.normal(0, 10, size=(K, 1, 1, 2)), (K, n, n, 2)).copy()  # uniform in x, y
    up, down = np.full(K, 0.5), np.full(K, 0.4)
    out, pol = np.empty_like(Vn), np.empty(Vn.shape, np.int8)
    stage_step(Vn, W, up, down, pg, yg, xg, -np.inf, 900.0, 50e3, 0.02, out, pol)
    k, j, i = 2, 3, 6

    def wind(c):
        return lambda pm: float(np.interp(pm, pg, W[:, j, i, c]))

    q = q_values(xg[i], yg[j], pg[k], wind(0), wind(1), 0.5, 0.4, Vn, pg, yg, xg, 900.0, 50e3, 0.02)
    assert q.min() == pytest.approx(out[k, j, i], abs=1e-12)
    assert int(np.argmin(q)) == pol[k, j, i]


def test_field_point_is_grid_wind_at_one_node():
    from romexp.planners.pressure_dp import field_point

    rng = np.random.default_rng(3)
    ft, fp, fy, fx = (
        np.arange(4) * 3600.0,
        np.linspace(5e3, 12e3, 5),
        np.linspace(-1e6, 1e6, 7),
        np.linspace(-1e6, 1e6, 6),
    )
    F = rng.normal(size=(4, 5, 7, 6, 2))
    for q in ([1234.0, 7000.0, -3e5, 4e5], [-10.0, 4000.0, 2e6, -2e6], [3 * 3600.0, 12e3, 1e6, 1e6]):
        ref = grid_wind(F, *(interp_matrix(ax, np.array([v])) for ax, v in zip((ft, fp, fy, fx), q, strict=True)))
        got = field_point(F, ft, fp, fy, fx, *q)
        np.testing.assert_allclose(got, ref[0, 0, 0, 0], atol=1e-12)


def test_stages_in_chunks_give_the_whole_horizon_numbers():
    """A horizon computed as its tail then its head (V_T of the head = the tail's first stage,
    float64) equals the horizon computed at once, bit for bit: what the navigator's spread relies on."""
    pg, yg, xg = _axes(K=5, n=15, h=10e3)
    rng = np.random.default_rng(3)
    Ws = rng.normal(0.0, 8.0, size=(10, pg.size, yg.size, xg.size, 2))
    rates = (np.full(pg.size, 0.6), np.full(pg.size, 0.2))
    V_T = terminal_value(xg, yg, pg.size, 50e3, 5.0)
    args = (pg, yg, xg, 900.0, 50e3, 0.02)
    whole, _ = backward_values(lambda s: Ws[s], lambda s: rates, 10, V_T, *args, dtype=np.float64)
    tail, _ = backward_values(lambda s: Ws[6 + s], lambda s: rates, 4, V_T, *args, dtype=np.float64)
    head, _ = backward_values(lambda s: Ws[s], lambda s: rates, 6, tail[0], *args, dtype=np.float64)
    np.testing.assert_array_equal(np.concatenate([head[:-1], tail]), whole)
    assert np.ptp(whole[0]) > 0.5  # the winds matter: a constant V would make the test empty
