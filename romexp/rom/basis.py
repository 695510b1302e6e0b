"""A modal basis: mean field plus orthonormal spatial modes, and what can be done with it.

Velocity expansion (paper eq. PODexpansion, with the temporal mean ubar removed first):
    v(x, t) ~= ubar(x) + sum_i a_i(t) phi_i(x)
The inner product is the volume average
    <f, g> = (1/|Omega|) sum_c w_c * integral f_c g_c dV
(``w_c`` per velocity component, see ``romexp.data.grid``), so modes are dimensionless
with unit mean square and the coefficients ``a`` are in m/s; the energies are the POD
eigenvalues in m2 s-2 (mean-square velocity carried by each mode).
Arrays: ``mean`` (n_comp, nz, ny, nx) in m/s, ``modes`` (r, n_comp, nz, ny, nx).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from romexp.data.grid import Grid
from romexp.data.interp import TrilinearWeights


@dataclass(eq=False)
class ModalBasis:
    grid: Grid
    components: tuple[str, ...]
    component_weights: np.ndarray
    mean: np.ndarray
    modes: np.ndarray
    energies: np.ndarray
    spectrum: np.ndarray | None = None

    @property
    def n_modes(self) -> int:
        return int(self.modes.shape[0])

    @property
    def quadrature(self) -> np.ndarray:
        """Weights (n_comp, nz, ny, nx) of the volume-averaged component-weighted inner product."""
        vol = self.grid.cell_volume / self.grid.volume
        return self.component_weights[:, None, None, None] * vol[None]

    def inner(self, f: np.ndarray, g: np.ndarray) -> np.ndarray:
        """<f, g> over the trailing (n_comp, z, y, x) axes."""
        return np.tensordot(f * self.quadrature, g, axes=([-4, -3, -2, -1], [-4, -3, -2, -1]))

    def project(self, fields: np.ndarray) -> np.ndarray:
        """Coefficients a_i = <v - ubar, phi_i> of fields (..., n_comp, z, y, x): (..., r)."""
        fl = (fields - self.mean) * self.quadrature
        return np.tensordot(fl, self.modes, axes=([-4, -3, -2, -1], [1, 2, 3, 4]))

    def reconstruct(self, a: np.ndarray) -> np.ndarray:
        """ubar + sum_i a_i phi_i for coefficients (..., r): fields (..., n_comp, z, y, x)."""
        return self.mean + np.tensordot(np.asarray(a, float), self.modes, axes=([-1], [0]))

    def component_index(self, name: str) -> int:
        return self.components.index(name)

    def horizontal_at(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Mean (p, 2) and modes (p, 2, r) of (u, v) at positions (p, 3), trilinearly.

        The measurement model of a sensor at x_s is  (u, v)(x_s) - ubar(x_s) = C(x_s) a.
        """
        tw = TrilinearWeights.at(self.grid, points)
        iu, iv = self.component_index("u"), self.component_index("v")
        mean = np.stack([tw(self.mean[iu]), tw(self.mean[iv])], axis=-1)
        modes = np.stack([tw(self.modes[:, iu]), tw(self.modes[:, iv])], axis=0)  # (2, r, p)
        return mean, np.transpose(modes, (2, 0, 1))

    def measurement_matrix(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(ybar, C): stacked mean (2p,) and C (2p, r) of (u, v) at each position, rows (u1, v1, u2, ...)."""
        mean, modes = self.horizontal_at(points)
        return mean.reshape(-1), modes.reshape(mean.size, self.n_modes)
