"""The closed loop's two paths to the true field (``romexp.sim.loop``): ``TabulatedTruth``, the fast
one (per-snapshot tables interpolated in time, exact because everything the loop needs is linear
in the field and the field is linear in time between snapshots), and ``DirectTruth``, the plain
reference the tests compare it with; and the agent's RK4 advection in the true wind.
"""

from __future__ import annotations

import numpy as np

from romexp.data.interp import TrilinearWeights
from romexp.sim.step import basis_at_point, basis_table, field_at_point, grid_axes
from romexp.sim.truth import TrueWind


def horizontal_rmse(basis, a_hat: np.ndarray, truth_field: np.ndarray) -> float:
    """Volume-weighted RMS (m/s) of the (u, v) difference between ubar + Phi a_hat and the truth."""
    est = basis.reconstruct(a_hat)
    iu, iv = basis.component_index("u"), basis.component_index("v")
    w = basis.grid.cell_volume / basis.grid.volume
    d2 = (est[iu] - truth_field[iu]) ** 2 + (est[iv] - truth_field[iv]) ** 2
    return float(np.sqrt(np.sum(w * d2) / 2.0))


class DirectTruth:
    """The reference: every quantity from the full true field at t, as written in the paper.

    With a forecast ``ref`` (anchored model) the estimation side sees the error v_true - f."""

    def __init__(self, wind: TrueWind, basis, sensors: np.ndarray, agent_is_sensor: bool, ref: TrueWind | None = None):
        self.wind, self.basis, self.sensors, self.agent = wind, basis, sensors, agent_is_sensor
        self.ref = ref
        self.iu, self.iv = basis.component_index("u"), basis.component_index("v")

    def _field(self, t: float) -> np.ndarray:
        """The field the basis describes at t: the truth, or its forecast error."""
        f = self.wind.field(t)
        return f if self.ref is None else f - self.ref.field(t)

    def observe(self, xk: np.ndarray, t: float):
        pos = np.vstack([self.sensors, xk[None]]) if self.agent else self.sensors
        meas = self.wind.at(pos, t)
        if self.ref is not None:
            meas = meas - self.ref.at(pos, t)
        y_true = np.column_stack([meas[:, self.iu], meas[:, self.iv]]).reshape(-1)
        ybar, C = self.basis.measurement_matrix(pos)
        return y_true, ybar, C, pos, self.wind.velocity3(xk[None], t)[0]

    def coeffs(self, t: float) -> np.ndarray:
        return self.basis.project(self._field(t))

    def rmse(self, a_hat: np.ndarray, t: float) -> float:
        return horizontal_rmse(self.basis, a_hat, self._field(t))

    def predicted_wind(self, xk: np.ndarray, a_hat: np.ndarray, t: float) -> np.ndarray:
        vp = self._predicted_error(xk, a_hat)
        return vp if self.ref is None else vp + self.ref.velocity3(xk[None], t)[0]

    def _predicted_error(self, xk: np.ndarray, a_hat: np.ndarray) -> np.ndarray:
        basis = self.basis
        mean_p, modes_p = basis.horizontal_at(xk[None])
        vp = np.zeros(3)
        vp[:2] = mean_p[0] + modes_p[0] @ a_hat
        if "w" in basis.components:
            iw = basis.component_index("w")
            tw = TrilinearWeights.at(basis.grid, xk[None])
            vp[2] = tw(basis.mean[iw])[0] + tw(basis.modes[:, iw]).reshape(-1) @ a_hat
        return vp

    def advance(self, xk, u, t, dt, n_sub, z_lo, z_hi, vertical, v_first=None):
        return advance_direct(self.wind, xk, u, t, dt, n_sub, z_lo, z_hi, vertical)


class TabulatedTruth:
    """The fast path: per-snapshot tables interpolated in time (exact; module docstring)."""

    def __init__(self, wind: TrueWind, basis, sensors: np.ndarray, agent_is_sensor: bool, ref: TrueWind | None = None):
        self.wind, self.basis, self.agent = wind, basis, agent_is_sensor
        self.ref = ref
        Fv = wind.fields  # (T, nc, z, y, x): the truth, which moves the agent
        F = Fv if ref is None else Fv - ref.fields  # what the basis describes (truth or error)
        T = F.shape[0]
        r = basis.n_modes
        comps = tuple(basis.components)
        iu, iv = comps.index("u"), comps.index("v")
        self.times = wind.times
        self.A = basis.project(F)  # (T, r)
        # field RMSE pieces on (u, v), volume weights
        w = (basis.grid.cell_volume / basis.grid.volume).reshape(-1)
        d = (basis.mean[[iu, iv]][None] - F[:, [iu, iv]]).reshape(T, 2, -1)
        dw = d * w
        Ph = basis.modes[:, [iu, iv]].reshape(r, 2, d.shape[-1])
        self.Dnn = np.einsum("tcg,tcg->t", dw, d)
        self.Dn1 = np.einsum("tcg,tcg->t", dw[:-1], d[1:]) if T > 1 else np.zeros(0)
        self.P = np.einsum("tcg,rcg->tr", dw, Ph)
        self.G = np.einsum("rcg,scg->rs", Ph * w, Ph)
        # fixed sensors: truth samples per snapshot, (u, v) rows; measurement rows
        self.sensors = sensors
        tw = TrilinearWeights.at(wind.grid, sensors)
        samp = tw(F)  # (T, nc, p)
        self.Yf = np.stack([samp[:, iu], samp[:, iv]], axis=-1).reshape(T, -1)  # (T, 2p): u1, v1, ...
        self.ybar_f, self.C_f = basis.measurement_matrix(sensors)
        # point sampling of the truth (agent) and of the basis (agent's row, predicted wind)
        self.axes_t = grid_axes(wind.grid)
        self.axes_b = grid_axes(basis.grid)
        self.same_grid = self.axes_t == self.axes_b
        self.Ft = Fv.reshape(T, len(comps), -1)
        self.Fr = None if ref is None else ref.fields.reshape(T, len(comps), -1)
        self.slot = [("u", "v", "w").index(c) for c in comps]
        self.Bt = basis_table(basis)  # (G, nc, r + 1): [mean, mode 1..r] per component
        self.iu, self.iv = iu, iv
        self.iw = comps.index("w") if "w" in comps else None
        self._last: tuple[np.ndarray, np.ndarray] | None = None  # (x_k, basis values at x_k)

    def bracket(self, t: float):
        return self.wind.bracket(t)

    def coeffs(self, t: float) -> np.ndarray:
        i, j, s = self.bracket(t)
        return self.A[i].copy() if s == 0.0 else (1 - s) * self.A[i] + s * self.A[j]

    def rmse(self, a_hat: np.ndarray, t: float) -> float:
        i, j, s = self.bracket(t)
        if s == 0.0:
            dd, p = self.Dnn[i], self.P[i]
        else:  # j = i + 1
            dd = (1 - s) ** 2 * self.Dnn[i] + 2 * s * (1 - s) * self.Dn1[i] + s**2 * self.Dnn[j]
            p = (1 - s) * self.P[i] + s * self.P[j]
        a = np.asarray(a_hat, float)
        total = dd + 2.0 * float(a @ p) + float(a @ self.G @ a)
        return float(np.sqrt(max(total, 0.0) / 2.0))

    def truth3(self, p, t: float, fields: np.ndarray | None = None) -> np.ndarray:
        """velocity3 of the truth (or of ``fields``, e.g. the forecast) at one point (3,)."""
        return field_at_point(self.axes_t, self.bracket, self.Ft if fields is None else fields, p, t, self.slot)

    def _basis_at(self, xk: np.ndarray) -> np.ndarray:
        """(nc, r + 1) basis values [mean, modes] at the agent (cached for the step)."""
        if self._last is not None and np.array_equal(self._last[0], xk):
            return self._last[1]
        vals = basis_at_point(self.axes_b, self.Bt, xk)
        self._last = (xk.copy(), vals)
        return vals

    def observe(self, xk: np.ndarray, t: float):
        i, j, s = self.bracket(t)
        yf = self.Yf[i] if s == 0.0 else (1 - s) * self.Yf[i] + s * self.Yf[j]
        v_agent = self.truth3(xk, t)
        if not self.agent:
            return yf.copy(), self.ybar_f, self.C_f, self.sensors, v_agent
        b = self._basis_at(xk)
        y_agent = v_agent[:2] if self.Fr is None else v_agent[:2] - self.truth3(xk, t, self.Fr)[:2]
        y_true = np.concatenate([yf, y_agent])
        ybar = np.concatenate([self.ybar_f, b[[self.iu, self.iv], 0]])
        C = np.vstack([self.C_f, b[[self.iu, self.iv], 1:]])
        return y_true, ybar, C, np.vstack([self.sensors, xk[None]]), v_agent

    def predicted_wind(self, xk: np.ndarray, a_hat: np.ndarray, t: float) -> np.ndarray:
        b = self._basis_at(xk)
        vp = np.zeros(3)
        vp[0] = b[self.iu, 0] + b[self.iu, 1:] @ a_hat
        vp[1] = b[self.iv, 0] + b[self.iv, 1:] @ a_hat
        if self.iw is not None:
            vp[2] = b[self.iw, 0] + b[self.iw, 1:] @ a_hat
        return vp if self.Fr is None else vp + self.truth3(xk, t, self.Fr)

    def advance(self, xk, u, t, dt, n_sub, z_lo, z_hi, vertical, v_first=None):
        """RK4 as ``advance_direct``, the first stage from ``v_first`` (the truth at (x_k, t))."""
        return rk4_agent(self.truth3, xk, u, t, dt, n_sub, z_lo, z_hi, vertical, v_first)


def rk4_agent(
    wind,
    x: np.ndarray,
    u: float,
    t: float,
    dt: float,
    n_sub: int,
    z_lo: float,
    z_hi: float,
    vertical: bool,
    v_first: np.ndarray | None = None,
) -> np.ndarray:
    """RK4 of x' = v_true(x, t) + u e_z over dt in ``n_sub`` substeps, ``wind(p, s) -> (3,)``;
    w is used only when ``vertical``; the altitude is kept in [z_lo, z_hi]; ``v_first`` (the
    truth at (x, t), if already sampled) replaces the first stage's wind evaluation."""

    def f(p: np.ndarray, s: float, v: np.ndarray | None = None) -> np.ndarray:
        v = np.array(wind(p, s) if v is None else v, dtype=float)
        if not vertical:
            v[2] = 0.0
        v[2] += u
        return v

    h = dt / n_sub
    p = np.array(x, dtype=float)
    for i in range(n_sub):
        s = t + i * h
        k1 = f(p, s, v_first if i == 0 else None)
        k2 = f(p + 0.5 * h * k1, s + 0.5 * h)
        k3 = f(p + 0.5 * h * k2, s + 0.5 * h)
        k4 = f(p + h * k3, s + h)
        p = p + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        p[2] = min(max(p[2], z_lo), z_hi)
    return p


def advance_direct(
    truth: TrueWind, x: np.ndarray, u: float, t: float, dt: float, n_sub: int, z_lo: float, z_hi: float, vertical: bool
) -> np.ndarray:
    """RK4 of x' = v_true(x, t) + u e_z over dt, sampling the truth directly (the reference path)."""
    return rk4_agent(lambda p, s: truth.velocity3(p[None], s)[0], x, u, t, dt, n_sub, z_lo, z_hi, vertical)
