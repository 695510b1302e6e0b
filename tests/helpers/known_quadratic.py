"""Known quadratic systems and datasets built from them (helpers of the data-driven ROM tests).

``energy_preserving_system`` gives da/dt = b + L a + Q(a, a) with a quadratic term that
conserves |a|^2 (its fully symmetric part is removed) and a damped L: trajectories stay
bounded and are genuinely nonlinear. Time and amplitude scales map the nondimensional
system to physical units: t = T0 t', a = U0 a' gives b = U0/T0 b', L = L'/T0, Q = Q'/(U0 T0).
"""

from __future__ import annotations

import itertools

import numpy as np
import xarray as xr


def energy_preserving_system(r=4, seed=0, damping=0.3, rotation=1.0, quad=1.0, forcing=0.5):
    rng = np.random.default_rng(seed)
    S = rng.standard_normal((r, r))
    L = -damping * np.eye(r) + rotation * (S - S.T) / 2 + 0.1 * damping * np.diag(rng.uniform(-1, 1, r))
    Q = quad * rng.standard_normal((r, r, r))
    sym = sum(np.transpose(Q, p) for p in itertools.permutations(range(3))) / 6.0
    Q = Q - sym  # sum_k a_k Q(a, a)_k = 0
    b = forcing * rng.standard_normal(r)
    return b, L, Q


def scaled(b, L, Q, T0, U0):
    return b * U0 / T0, L / T0, Q / (U0 * T0)


def rhs(b, L, Q, a):
    return b + a @ L.T + np.einsum("kij,ni,nj->nk", Q, a, a)


def integrate(b, L, Q, a0, dt, n, substeps=4):
    """RK4 trajectories (n_traj, n + 1, r) from initial states a0 (n_traj, r), sampled every dt."""
    a = np.atleast_2d(np.asarray(a0, float)).copy()
    h = dt / substeps
    out = np.empty((a.shape[0], n + 1, a.shape[1]))
    out[:, 0] = a
    for k in range(n):
        for _ in range(substeps):
            k1 = rhs(b, L, Q, a)
            k2 = rhs(b, L, Q, a + 0.5 * h * k1)
            k3 = rhs(b, L, Q, a + 0.5 * h * k2)
            k4 = rhs(b, L, Q, a + h * k3)
            a = a + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        out[:, k + 1] = a
    return out


def segment_times(n_seg, n, dt, gap_steps=7.0):
    """Times (n_seg * n,) of n_seg runs of n samples every dt, separated by gaps of gap_steps * dt."""
    starts = np.arange(n_seg) * (n - 1 + gap_steps) * dt
    return (starts[:, None] + np.arange(n)[None] * dt).reshape(-1)


def dataset(basis, coeffs, times, segment_ids=None, **attrs) -> xr.Dataset:
    """Contract dataset whose snapshots are ubar + Phi a exactly, at the given times."""
    fields = basis.reconstruct(coeffs)
    g = basis.grid
    data = {c: (("time", "z", "y", "x"), fields[:, i], {"units": "m s-1"}) for i, c in enumerate(basis.components)}
    coords = {"time": ("time", np.asarray(times, float)), "z": ("z", g.z), "y": ("y", g.y), "x": ("x", g.x)}
    if segment_ids is not None:
        coords["segment"] = ("time", np.asarray(segment_ids))
    return xr.Dataset(data, coords=coords, attrs=attrs)


def to_pod_frame(pod_basis, true_basis):
    """(g, P): alpha = g(a) = pod.project(ubar + Phi a) and its linear part P (rates map by P)."""
    r = true_basis.n_modes
    g0 = pod_basis.project(true_basis.reconstruct(np.zeros(r)))
    P = pod_basis.project(true_basis.reconstruct(np.eye(r))) - g0  # (r_true, r_pod) rows e_i
    P = P.T  # alpha = g0 + P a

    def g(a):
        return g0 + np.asarray(a) @ P.T

    return g, P
