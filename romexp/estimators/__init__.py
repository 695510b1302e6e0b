"""Estimators of the modal coefficients: EKF (filterpy), UKF, GP correction, open-loop, oracle."""

from romexp.estimators.ekf import EKFEstimator
from romexp.estimators.gp import GPCorrection
from romexp.estimators.open_loop import OpenLoopEstimator
from romexp.estimators.oracle import OracleEstimator
from romexp.estimators.ukf import UKFEstimator

__all__ = ["EKFEstimator", "GPCorrection", "OpenLoopEstimator", "OracleEstimator", "UKFEstimator"]
