"""Oracle planner: the same MPC, planning in the TRUE wind of the test span (the ceiling).

At setup the horizontal wind of the held-out span (``PlanningContext.truth``) is written
exactly as ubar_T + sum_j c_j(t) psi_j(x) with a POD of all its snapshots (every mode of
non-zero energy, so each snapshot is reproduced to round-off; a steady truth is its mean
with one zero mode); at each plan the coefficients
c_j(t + i dt) are interpolated linearly in time between snapshots, which is exactly how the
closed loop's true wind varies in time (``romexp.sim.truth``). The ROM forecast passed to
``plan`` is ignored. The spatial interpolation is the planner's B-spline, so what remains
between this planner and perfect knowledge is the Euler discretization and local minima.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from romexp.data.contract import stack_velocity
from romexp.data.grid import Grid
from romexp.interfaces import PlanningContext, PlanResult
from romexp.planners.sqp import SQPPlanner
from romexp.planners.wind import WindInterpolant
from romexp.rom.basis import ModalBasis
from romexp.rom.pod import fit_pod


def truth_modes(truth) -> tuple[ModalBasis, np.ndarray, np.ndarray]:
    """(basis, snapshot times (T,) s, coefficients (T, r)) writing the horizontal wind of the test
    span ``truth`` exactly (module docstring); ``truth`` None is a clear error."""
    if truth is None:
        raise ValueError(
            "an oracle planner (planner=oracle, dp_oracle) plans in the true wind and needs the test "
            "span (PlanningContext.truth); the closed loop provides it"
        )
    comps = ("u", "v")
    snaps = stack_velocity(truth, comps)
    grid = Grid.from_dataset(truth)
    if np.abs(snaps - snaps[:1]).max() <= 1e-12 * max(float(np.abs(snaps).max()), 1.0):
        # a steady truth is its mean exactly; POD has no mode to give, the planner's wind takes
        # at least one: a zero mode whose coefficient stays 0
        basis = ModalBasis(
            grid=grid,
            components=comps,
            component_weights=np.ones(2),
            mean=snaps[0].copy(),
            modes=np.zeros((1,) + snaps.shape[1:]),
            energies=np.zeros(1),
            spectrum=np.zeros(snaps.shape[0]),
        )
    else:
        basis = fit_pod(snaps, grid, comps, np.ones(2))
    return basis, np.asarray(truth["time"].values, float), basis.project(snaps)


def interpolate_coeffs(times: np.ndarray, coeffs: np.ndarray, t: float, dt: float, n: int) -> np.ndarray:
    """(n + 1, r) coefficients at t + i dt, i = 0..n, linear in time between the snapshots."""
    tt = t + dt * np.arange(n + 1)
    return np.column_stack([np.interp(tt, times, c) for c in coeffs.T])


class OraclePlanner(SQPPlanner):
    def setup(self, context: PlanningContext, wind: WindInterpolant | None = None) -> None:
        basis, self.truth_times_, self.truth_coeffs_ = truth_modes(context.truth)
        self.truth_basis_ = basis
        super().setup(dataclasses.replace(context, basis=basis), wind)

    def true_coeffs(self, t: float) -> np.ndarray:
        """(N + 1, r) coefficients of the true wind at t + i dt, i = 0..N."""
        return interpolate_coeffs(self.truth_times_, self.truth_coeffs_, t, self.dt, self.N)

    def plan(self, x0: np.ndarray, t: float, coeffs: np.ndarray) -> PlanResult:
        return super().plan(x0, t, self.true_coeffs(t))
