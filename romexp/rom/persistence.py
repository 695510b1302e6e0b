"""Persistence: the frozen-coefficient baseline, da/dt = 0 (b = L = Q = 0) on the POD basis.

Its forecast is the current state at every lead, which any dynamical model must beat at
short leads to be worth its cost; its step Jacobian is the identity.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from romexp.data.contract import stack_velocity
from romexp.rom.params import check_integration, check_truncation
from romexp.rom.pod import pod_from_dataset
from romexp.rom.quadratic import QuadraticROM


class Persistence(QuadraticROM):
    """POD basis of the training snapshots with frozen coefficients.

    n_modes, energy: POD truncation (see ``romexp.rom.pod.fit_pod``).
    max_substep_s, bound_factor: as in ``QuadraticROM`` (the map is the identity, so they
    only matter for the blow-up guard, which never triggers from a training-sized state).
    """

    def __init__(
        self,
        n_modes: int | None = 10,
        energy: float | None = None,
        max_substep_s: float = 600.0,
        bound_factor: float = 3.0,
    ):
        check_truncation(n_modes, energy)
        self.n_modes_requested = n_modes
        self.energy = energy
        self.max_substep_s, self.bound_factor = check_integration(max_substep_s, bound_factor)

    def fit(self, train: xr.Dataset) -> Persistence:
        self.basis_ = pod_from_dataset(train, n_modes=self.n_modes_requested, energy=self.energy)
        r = self.basis_.n_modes
        self.b_ = np.zeros(r)
        self.L_ = np.zeros((r, r))
        self.Q_ = np.zeros((r, r, r))
        self.train_coeffs_ = self.basis_.project(stack_velocity(train, self.basis_.components))
        self._set_bound(self.train_coeffs_)
        self._fit_statistics(train)
        return self
