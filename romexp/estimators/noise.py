"""Noise covariances shared by the Kalman filters.

Process noise over a step dt (s):  Q = q^2 * diag(lambda) * dt / 3600,
    lambda the POD energies (m2 s-2) and q = ``process_std_frac`` the fraction of each
    mode's RMS amplitude the model may be wrong by per hour.
Measurement noise:  R = (sigma^2 + sigma_rep^2) I,
    sigma the sensor noise std (m/s) and sigma_rep the representation error of the
    truncated basis (unresolved wind at a point), by default the RMS of the discarded
    POD energy per velocity component.
"""

from __future__ import annotations

import numpy as np

from romexp.rom.basis import ModalBasis


def process_noise(basis: ModalBasis, process_std_frac: float, dt: float) -> np.ndarray:
    return np.diag(process_std_frac**2 * np.asarray(basis.energies, float) * dt / 3600.0)


def representation_std(basis: ModalBasis) -> float:
    """RMS (m/s) of the part of the training field the basis does not resolve, per component."""
    if basis.spectrum is None:
        return 0.0
    spec = np.asarray(basis.spectrum, float)
    discarded = max(float(spec.sum() - np.sum(basis.energies)), 0.0)
    return float(np.sqrt(discarded / len(basis.components)))


def measurement_noise(n: int, noise_std: float, rep_std: float) -> np.ndarray:
    return np.eye(n) * (noise_std**2 + rep_std**2)


def initial_covariance(basis: ModalBasis, scale: float = 1.0) -> np.ndarray:
    """P0 = scale * diag(lambda): the climatological spread of each coefficient."""
    return np.diag(scale * np.asarray(basis.energies, float))
