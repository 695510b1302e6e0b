"""Planning in the TRUE wind (``planner.wind=truth``, the ceiling of every planner).

At set-up the horizontal wind of the held-out span (``PlanningContext.truth``) is written exactly
as ubar_T + sum_j c_j(t) psi_j(x) with a POD of all its snapshots (every mode of non-zero energy,
so each snapshot is reproduced to round-off; a steady truth is its mean with one zero mode); at
each plan the coefficients c_j(t + i dt) are interpolated linearly in time between snapshots,
which is exactly how the closed loop's true wind varies in time (``romexp.sim.truth``). The
forecast passed to ``plan`` is then ignored. The spatial interpolation stays the planner's own
(B-spline, DP nodes), so what remains between such a planner and perfect knowledge is its
discretization and its local minima.

A planner composes this module: ``TruthWind.for_planner(wind, context)`` gives the context to set
up on (the truth's basis for "truth") and the true coefficients (None for "forecast").
"""

from __future__ import annotations

import dataclasses

import numpy as np

from romexp.data.contract import stack_velocity
from romexp.data.grid import Grid
from romexp.interfaces import PlanningContext
from romexp.planners.checks import check_choice
from romexp.rom.basis import ModalBasis
from romexp.rom.pod import fit_pod

WIND_SOURCES = ("forecast", "truth")


def truth_modes(truth) -> tuple[ModalBasis, np.ndarray, np.ndarray]:
    """(basis, snapshot times (T,) s, coefficients (T, r)) writing the horizontal wind of the test
    span ``truth`` exactly (module docstring); ``truth`` None is a clear error."""
    if truth is None:
        raise ValueError(
            "planner.wind=truth plans in the true wind and needs the test span "
            "(PlanningContext.truth); the closed loop provides it"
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


def check_wind(value) -> str:
    """``planner.wind``: "forecast" (the predicted wind) or "truth" (the true wind of the test span)."""
    return check_choice("wind", value, WIND_SOURCES)


@dataclasses.dataclass(frozen=True)
class TruthWind:
    """The true wind of the test span on its own exact POD basis (module docstring)."""

    basis: ModalBasis
    times: np.ndarray  # (T,) s
    coeffs: np.ndarray  # (T, r)

    @classmethod
    def from_truth(cls, truth) -> TruthWind:
        return cls(*truth_modes(truth))

    @classmethod
    def for_planner(cls, wind: str, context: PlanningContext) -> tuple[PlanningContext, TruthWind | None]:
        """(the context a planner sets up on, the true wind or None) for ``planner.wind`` = ``wind``."""
        if check_wind(wind) == "forecast":
            return context, None
        tw = cls.from_truth(context.truth)
        return dataclasses.replace(context, basis=tw.basis), tw

    def at(self, t: float, dt: float, n: int) -> np.ndarray:
        """(n + 1, r) true coefficients at t + i dt, i = 0..n."""
        return interpolate_coeffs(self.times, self.coeffs, t, dt, n)
