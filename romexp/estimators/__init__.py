"""Estimators of the modal coefficients: EKF (filterpy), UKF, GP correction, open-loop, oracle; and
``ErrorGP``, the forecast error's GP continuous in (x, y, pressure, t) of the pressure navigator."""

from romexp.estimators.ekf import EKFEstimator
from romexp.estimators.error_gp import ErrorGP
from romexp.estimators.gp import GPCorrection
from romexp.estimators.open_loop import OpenLoopEstimator
from romexp.estimators.oracle import OracleEstimator
from romexp.estimators.ukf import UKFEstimator

__all__ = ["EKFEstimator", "ErrorGP", "GPCorrection", "OpenLoopEstimator", "OracleEstimator", "UKFEstimator"]
