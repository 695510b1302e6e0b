"""Backward dynamic programming over (pressure, y, x) for a balloon with three actions.

The state is the balloon's position (x, y) (m, east/north of the station) and pressure p (Pa);
the actions are down (pump: p rises at ``down`` Pa/s), stay (p held) and up (vent: p falls at
``up`` Pa/s), each held for one stage of ``dt`` seconds. The value V(s, p, y, x) is the expected
time (hours) outside the station's radius R from stage s to the end of the horizon,

    V(s, n) = min_a [ c(n, n'_a) + V(s + 1, n'_a) ],   V(S, n) = V_T(n),

with n'_a the end of the stage from node n under action a: p' = clip(p -+ rate dt) inside the
pressure band, and (x', y') = (x, y) + dt w(x, y, (p + p') / 2) with the horizontal wind w of the
stage's start read at the mid-stage pressure (linear between the band's levels). The stage cost
is the trapezoid of the outside indicator, c = dt_h (1[d > R] + 1[d' > R]) / 2, plus a small
shaping eps dt_h (max(0, d - R) + max(0, d' - R)) / (2 R) that points back toward the station
from where the indicator is flat. V(s + 1, .) is read at n' trilinearly on the node grid (a
semi-Lagrangian step; clamped at the grid's faces). ``terminal_value`` is the terminal cost of
an open horizon: the hours it takes to come back inside R at ``return_speed`` m/s.

Numerics are pure functions on arrays; the stage loop is compiled (numba) because each stage
reads V at 3 x (nodes) scattered points, which NumPy cannot do without (nodes x 8) temporaries;
its pressure levels run in parallel threads (``NUMBA_NUM_THREADS``; every node is written by one
thread only, so the result does not depend on the number of threads).
"""

from __future__ import annotations

import numba
import numpy as np

from romexp.kernels._jit import njit
from romexp.kernels.field import field_point

__all__ = ["backward_values", "field_point", "grid_wind", "interp_matrix", "q_values", "stage_step", "terminal_value"]

HOURS = 1.0 / 3600.0


def interp_matrix(axis: np.ndarray, q: np.ndarray) -> np.ndarray:
    """(len(q), len(axis)) linear-interpolation weights onto ``axis`` (ascending), clamped at its ends."""
    axis, q = np.asarray(axis, float), np.clip(np.asarray(q, float), axis[0], axis[-1])
    i = np.clip(np.searchsorted(axis, q, side="right") - 1, 0, axis.size - 2)
    w = (q - axis[i]) / (axis[i + 1] - axis[i])
    M = np.zeros((q.size, axis.size))
    M[np.arange(q.size), i] = 1.0 - w
    M[np.arange(q.size), i + 1] += w
    return M


def grid_wind(field: np.ndarray, Wt: np.ndarray, Wp: np.ndarray, Wy: np.ndarray, Wx: np.ndarray) -> np.ndarray:
    """Multilinear interpolation of ``field`` (time, p, y, x, 2) onto a tensor grid, axis by axis.

    W*: interpolation matrices (``interp_matrix``) of the query times (S), pressures (K), y (ny)
    and x (nx) on the field's axes. Returns (S, K, ny, nx, 2). Multilinear interpolation is
    separable, so this equals reading the field point by point at every node."""
    a = np.tensordot(Wt, field, axes=(1, 0))  # (S, P, Y, X, 2)
    a = np.tensordot(a, Wp, axes=(1, 1))  # (S, Y, X, 2, K): BLAS products, not einsum's loops
    a = np.tensordot(a, Wy, axes=(1, 1))  # (S, X, 2, K, ny)
    a = np.tensordot(a, Wx, axes=(1, 1))  # (S, 2, K, ny, nx)
    return np.ascontiguousarray(np.moveaxis(a, 1, -1))


def terminal_value(xg: np.ndarray, yg: np.ndarray, n_p: int, radius_m: float, return_speed_mps: float) -> np.ndarray:
    """(K, ny, nx) hours to come back inside the radius at ``return_speed_mps`` (0 inside)."""
    d = np.hypot(xg[None, :], yg[:, None])
    v = np.maximum(d - radius_m, 0.0) / return_speed_mps * HOURS
    return np.broadcast_to(v, (n_p, *v.shape)).copy()


@njit
def _lerp_index(x0: float, h: float, n: int, q: float):
    f = (q - x0) / h
    if f <= 0.0:
        return 0, 0.0
    if f >= n - 1:
        return n - 2, 1.0
    i = int(f)
    if i > n - 2:
        i = n - 2
    return i, f - i


@njit
def _trilinear(V, p0, hp, y0, hy, x0, hx, p, y, x):
    K, ny, nx = V.shape
    k, wk = _lerp_index(p0, hp, K, p)
    j, wj = _lerp_index(y0, hy, ny, y)
    i, wi = _lerp_index(x0, hx, nx, x)
    a = (1 - wi) * V[k, j, i] + wi * V[k, j, i + 1]
    b = (1 - wi) * V[k, j + 1, i] + wi * V[k, j + 1, i + 1]
    c = (1 - wi) * V[k + 1, j, i] + wi * V[k + 1, j, i + 1]
    d = (1 - wi) * V[k + 1, j + 1, i] + wi * V[k + 1, j + 1, i + 1]
    return (1 - wk) * ((1 - wj) * a + wj * b) + wk * ((1 - wj) * c + wj * d)


@njit
def _outside(d, R, eps):
    return (1.0 if d > R else 0.0) + eps * max(d - R, 0.0) / R


@njit(parallel=True)
def stage_step(Vn, W, up, down, pg, yg, xg, p_ceil, dt, R, eps, out, policy):
    """One backward stage: ``out`` = min over actions of stage cost + Vn at the stage's end.

    Vn, out: (K, ny, nx) values at the next / this stage; W: (K, ny, nx, 2) wind (m/s) at this
    stage; up, down: (K,) rates (Pa/s) at this stage; pg, yg, xg: uniform ascending axes (Pa, m,
    m); p_ceil: the lowest pressure venting reaches (Pa, the balloon's ceiling, >= pg[0]);
    policy: (K, ny, nx) int8, the minimising action (0 down, 1 stay, 2 up)."""
    K, ny, nx = Vn.shape
    p0, hp = pg[0], pg[1] - pg[0]
    y0, hy = yg[0], yg[1] - yg[0]
    x0, hx = xg[0], xg[1] - xg[0]
    pmin, pmax = max(pg[0], p_ceil), pg[K - 1]
    dth = dt / 3600.0
    for k in numba.prange(K):  # the nodes are independent: the threads give the serial loop's numbers
        for j in range(ny):
            for i in range(nx):
                x, y, p = xg[i], yg[j], pg[k]
                d0 = np.sqrt(x * x + y * y)
                c0 = _outside(d0, R, eps)
                best, arg = np.inf, 1
                for m in range(3):  # stay first: ties go to stay
                    a = 1 if m == 0 else (0 if m == 1 else 2)
                    if a == 0:
                        p1 = max(min(p + down[k] * dt, pmax), p)
                    elif a == 2:
                        p1 = max(min(p - up[k] * dt, p), pmin) if p > pmin else p
                    else:
                        p1 = p
                    kk, wk = _lerp_index(p0, hp, K, 0.5 * (p + p1))
                    u = (1 - wk) * W[kk, j, i, 0] + wk * W[kk + 1, j, i, 0]
                    v = (1 - wk) * W[kk, j, i, 1] + wk * W[kk + 1, j, i, 1]
                    x1, y1 = x + u * dt, y + v * dt
                    d1 = np.sqrt(x1 * x1 + y1 * y1)
                    val = 0.5 * dth * (c0 + _outside(d1, R, eps)) + _trilinear(Vn, p0, hp, y0, hy, x0, hx, p1, y1, x1)
                    if val < best:
                        best, arg = val, a
                out[k, j, i] = best
                policy[k, j, i] = arg


def backward_values(
    wind_at, rates_at, n_stages: int, V_T, pg, yg, xg, dt, radius_m, eps=0.02, p_ceil=-np.inf, dtype=np.float32
):
    """Values of every stage by backward induction (module docstring).

    wind_at(s) -> (K, ny, nx, 2) wind (m/s) at the start of stage s; rates_at(s) -> ((K,), (K,))
    up and down rates (Pa/s) during it; V_T: (K, ny, nx) terminal value (hours); p_ceil: the
    ceiling (Pa, ``stage_step``). Returns V (n_stages + 1, K, ny, nx) in ``dtype`` (the stages
    are computed in float64; float32 halves a long horizon's memory) and the stage-0 policy
    (K, ny, nx) int8 (0 down, 1 stay, 2 up). Stages [a, b) of a longer horizon are the call
    with n_stages = b - a, wind_at/rates_at shifted by a and V_T = V[b] (float64: the same numbers)."""
    S = int(n_stages)
    K, ny, nx = V_T.shape
    V = np.empty((S + 1, K, ny, nx), dtype)
    nxt = np.array(V_T, dtype=np.float64, order="C")  # a copy: the stages write into it
    V[S] = nxt
    cur = np.empty_like(nxt)
    policy = np.empty((K, ny, nx), np.int8)
    for s in range(S - 1, -1, -1):
        up, down = rates_at(s)
        W = np.ascontiguousarray(wind_at(s), dtype=np.float64)
        stage_step(
            nxt,
            W,
            np.asarray(up, float),
            np.asarray(down, float),
            pg,
            yg,
            xg,
            float(p_ceil),
            float(dt),
            float(radius_m),
            float(eps),
            cur,
            policy,
        )
        V[s] = cur
        nxt, cur = cur, nxt
    return V, policy


def q_values(x, y, p, u, v, up, down, Vn, pg, yg, xg, dt, radius_m, eps=0.02, p_ceil=-np.inf) -> np.ndarray:
    """(3,) action values (down, stay, up) at one exact state: stage cost + Vn at the stage's end.

    (u, v): callables of pressure giving the wind (m/s) at (x, y) for the stage; Vn (K, ny, nx)."""
    top = max(pg[0], p_ceil)
    p1s = (max(min(p + down * dt, pg[-1]), p), p, max(min(p - up * dt, p), top) if p > top else p)
    d0 = float(np.hypot(x, y))
    out = np.empty(3)
    hp, hy, hx = pg[1] - pg[0], yg[1] - yg[0], xg[1] - xg[0]
    for a, p1 in enumerate(p1s):
        pm = 0.5 * (p + p1)
        x1, y1 = x + u(pm) * dt, y + v(pm) * dt
        d1 = float(np.hypot(x1, y1))
        c = 0.5 * dt * HOURS * (float(_outside(d0, radius_m, eps)) + float(_outside(d1, radius_m, eps)))
        out[a] = c + _trilinear(Vn, pg[0], hp, yg[0], hy, xg[0], hx, p1, y1, x1)
    return out
