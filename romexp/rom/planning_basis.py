"""The planning basis of a model anchored on a forecast: the forecast as modes of its own.

An anchored model predicts wind(x, t) = f(x, t) + ebar(x) + Phi(x) a(t) (``romexp.rom.anchored``).
Planners evaluate mean + modes @ coeffs, so the forecast of the test span is written on modes
of its own, known in advance:
    f(x, t_n) = fbar(x) + Psi(x) c_n       (POD of the T forecast snapshots, n = 0..T-1)
    planning basis:  mean = fbar + ebar,  modes = [Psi, Phi]  (r_f + r modes, not orthonormal)
    coefficients at t:  [c(t), a(t)],  c(t) linear in t between the snapshots (clamped at the
                        span's ends, as the true wind of ``romexp.sim.truth``)
Projection is affine and exact on the span of the snapshots, so c(t) interpolated is the
projection of the forecast interpolated in time: the planner's wind is the forecast itself
plus the error model's correction. r_f is the fewest POD modes that reproduce every forecast
snapshot to ``tol_mps`` at every grid point (max norm); with the rank of the snapshots as the
upper bound (then exact to round-off).
"""

from __future__ import annotations

import copy
import hashlib
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
import xarray as xr

from romexp.data.contract import forecast_fields, require_forecast
from romexp.rom.basis import ModalBasis
from romexp.rom.pod import fit_pod


@dataclass(eq=False)
class PlanningBasis:
    """``basis`` (mean fbar + ebar, modes [Psi, Phi]), forecast coefficients ``c`` (T, r_f) at ``times``."""

    basis: ModalBasis
    times: np.ndarray
    c: np.ndarray
    n_forecast_modes: int
    max_error_mps: float

    def forecast_coeffs(self, times: np.ndarray) -> np.ndarray:
        """(n, r_f) forecast coefficients at ``times`` (s): linear between snapshots, clamped."""
        times = np.atleast_1d(np.asarray(times, float))
        if self.n_forecast_modes == 0:
            return np.zeros((times.size, 0))
        if self.times.size == 1:
            return np.repeat(self.c, times.size, axis=0)
        i = np.clip(np.searchsorted(self.times, times, side="right") - 1, 0, self.times.size - 2)
        s = np.clip((times - self.times[i]) / (self.times[i + 1] - self.times[i]), 0.0, 1.0)
        return (1 - s)[:, None] * self.c[i] + s[:, None] * self.c[i + 1]

    def coeffs(self, t: float, dt: float, error_coeffs: np.ndarray) -> np.ndarray:
        """(N + 1, r_f + r): [c(t + i dt), a_i] for the error model's forecast ``error_coeffs`` (N + 1, r)."""
        a = np.atleast_2d(np.asarray(error_coeffs, float))
        c = self.forecast_coeffs(t + dt * np.arange(a.shape[0]))
        return np.concatenate([c, a], axis=1)


def build_planning_basis(test: xr.Dataset, error_basis: ModalBasis, tol_mps: float = 1e-3) -> PlanningBasis:
    """The planning basis of ``error_basis`` on the forecast of ``test`` (module docstring)."""
    require_forecast(test, "test span", "an anchored flow model plans in the forecast of the test span")
    comps = tuple(error_basis.components)
    F = forecast_fields(test, comps)  # (T, nc, z, y, x)
    if tuple(F.shape[2:]) != tuple(error_basis.grid.shape):
        raise ValueError(
            f"test span: forecast grid {F.shape[2:]} differs from the model's grid "
            f"{error_basis.grid.shape} (z, y, x); fit and test on the same grid"
        )
    times = np.asarray(test["time"].values, float)
    key = _key(F, times, error_basis, tol_mps)
    if key in _BUILT:  # the same test span and model as an earlier job of this process
        _BUILT.move_to_end(key)
        return copy.deepcopy(_BUILT[key])
    out = _build(F, times, error_basis, comps, tol_mps)
    _BUILT[key] = copy.deepcopy(out)
    while len(_BUILT) > _BUILT_MAX:
        _BUILT.popitem(last=False)
    return out


_BUILT: OrderedDict[str, PlanningBasis] = OrderedDict()
_BUILT_MAX = 4
"""The last planning bases this process built, by the content of their inputs (``_key``): the jobs
of a sweep on one test span with one fitted model (the fit cache) build it once."""


def _key(F: np.ndarray, times: np.ndarray, b: ModalBasis, tol_mps: float) -> str:
    g = b.grid
    h = hashlib.sha256(repr((float(tol_mps), tuple(b.components), sorted(g.periodic))).encode())
    for a in (F, times, b.mean, b.modes, b.energies, b.component_weights, g.x, g.y, g.z, g.cell_volume):
        arr = np.ascontiguousarray(np.asarray(a, dtype=np.float64))
        h.update(repr(arr.shape).encode())
        h.update(arr.tobytes())
    return h.hexdigest()


def _build(F: np.ndarray, times: np.ndarray, error_basis: ModalBasis, comps: tuple, tol_mps: float) -> PlanningBasis:
    T = F.shape[0]
    fbar = F.mean(axis=0)
    D = (F - fbar).reshape(T, -1)
    psi = np.zeros((0, *F.shape[1:]))
    c = np.zeros((T, 0))
    err = float(np.max(np.abs(D))) if D.size else 0.0
    if T >= 2 and err > tol_mps:
        pod = fit_pod(F, error_basis.grid, comps, error_basis.component_weights)  # every mode of non-zero energy
        c_all = pod.project(F)  # (T, rank)
        P = pod.modes.reshape(pod.n_modes, -1)
        R = D.copy()
        r_f = pod.n_modes
        for k in range(pod.n_modes):
            R -= np.outer(c_all[:, k], P[k])
            e = float(np.max(np.abs(R)))
            if e <= tol_mps:
                r_f = k + 1
                err = e
                break
            err = e
        psi, c = pod.modes[:r_f], c_all[:, :r_f]
        fbar = pod.mean
    modes = np.concatenate([psi, error_basis.modes], axis=0)
    energies = np.concatenate([np.mean(c**2, axis=0), np.asarray(error_basis.energies, float)])
    basis = ModalBasis(
        grid=error_basis.grid,
        components=comps,
        component_weights=error_basis.component_weights,
        mean=fbar + error_basis.mean,
        modes=modes,
        energies=energies,
        spectrum=None,
    )
    return PlanningBasis(basis=basis, times=times, c=c, n_forecast_modes=int(psi.shape[0]), max_error_mps=err)
