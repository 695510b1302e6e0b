"""Noise covariances shared by the Kalman filters.

Two sources for the initial covariance P0 and the process noise Q over a step dt (s),
chosen by the filters' ``covariance`` option:
- ``model``: the flow model's training error statistics (``romexp.rom.statistics``),
      P0 = f0^2 * coeff_cov_,    Q = q_s * residual_cov(dt),
  f0 = ``initial_std_frac``, q_s = ``process_scale``: full matrices, so the errors of the modes
  are correlated and one measurement moves every mode its error is correlated with;
- ``diagonal``: P0 = f0^2 * P0_loop (the loop passes diag(lambda), the POD energies) and
      Q = q^2 * diag(lambda) * dt / 3600,
  q = ``process_std_frac`` the fraction of each mode's RMS amplitude the model may be wrong
  by per hour;
- ``auto`` (default): ``model`` for a forecast-anchored model (``anchored = True``, whose
  coefficients are forecast errors) that exposes ``coeff_cov_`` and ``residual_cov``, else
  ``diagonal`` (the paper's choice, so the paper's pipeline keeps its numbers).
Measurement noise:  R = (sigma^2 + sigma_rep^2) I,
    sigma the sensor noise std (m/s) and sigma_rep the representation error of the
    truncated basis (unresolved wind at a point), by default the RMS of the discarded
    POD energy per velocity component.
"""

from __future__ import annotations

import numpy as np

from romexp.rom.basis import ModalBasis

COVARIANCE_OPTIONS = ("auto", "model", "diagonal")


def process_noise(basis: ModalBasis, process_std_frac: float, dt: float) -> np.ndarray:
    return np.diag(process_std_frac**2 * np.asarray(basis.energies, float) * dt / 3600.0)


def representation_std(basis: ModalBasis) -> float:
    """RMS (m/s) of the part of the training field the basis does not resolve, per component."""
    if basis.spectrum is None:
        return 0.0
    spec = np.asarray(basis.spectrum, float)
    discarded = max(float(spec.sum() - np.sum(basis.energies)), 0.0)
    return float(np.sqrt(discarded / len(basis.components)))


R_FLOOR = 1e-12
"""m2 s-2: the smallest measurement variance. Noise-free sensors and a basis with no discarded
energy give R = 0, and then S = C P C^T + R is singular whenever the rows outnumber the modes
(filterpy inverts S); 1e-12 m2 s-2 is a micrometre per second, far below any real sensor."""


def measurement_noise(n: int, noise_std: float, rep_std: float) -> np.ndarray:
    """R = max(sigma^2 + sigma_rep^2, R_FLOOR) I (n x n), m2 s-2."""
    return np.eye(n) * max(noise_std**2 + rep_std**2, R_FLOOR)


def initial_covariance(basis: ModalBasis, scale: float = 1.0) -> np.ndarray:
    """P0 = scale * diag(lambda): the climatological spread of each coefficient."""
    return np.diag(scale * np.asarray(basis.energies, float))


def has_statistics(model) -> bool:
    """True when the model exposes its training error statistics (``coeff_cov_``, ``residual_cov``)."""
    return getattr(model, "coeff_cov_", None) is not None and callable(getattr(model, "residual_cov", None))


def check_covariance_option(covariance: str) -> str:
    if covariance not in COVARIANCE_OPTIONS:
        raise ValueError(f"estimator.covariance={covariance!r}: one of {', '.join(COVARIANCE_OPTIONS)}")
    return covariance


def filter_covariances(
    model,
    P0_loop: np.ndarray,
    dt: float,
    covariance: str,
    initial_std_frac: float,
    process_std_frac: float,
    process_scale: float = 1.0,
) -> tuple[np.ndarray, np.ndarray, str]:
    """(P0, Q, source) of the module docstring; source is 'model' or 'diagonal'."""
    use_model = covariance == "model" or (
        covariance == "auto" and bool(getattr(model, "anchored", False)) and has_statistics(model)
    )
    if not use_model:
        P0 = np.asarray(P0_loop, float) * initial_std_frac**2
        return P0, process_noise(model.basis_, process_std_frac, dt), "diagonal"
    if not has_statistics(model):
        raise ValueError(
            f"estimator.covariance='model': the flow model {type(model).__name__} exposes no "
            "coeff_cov_ / residual_cov(dt) (its training spans hold no step pair); "
            "use covariance=auto or diagonal"
        )
    r = model.basis_.n_modes
    P0 = np.asarray(model.coeff_cov_, float) * initial_std_frac**2
    Q = np.asarray(model.residual_cov(dt), float) * process_scale
    if P0.shape != (r, r) or Q.shape != (r, r):
        raise ValueError(
            f"flow model {type(model).__name__}: coeff_cov_ {P0.shape} and residual_cov(dt) "
            f"{Q.shape} must be ({r}, {r}), the number of modes"
        )
    return P0, Q, "model"
