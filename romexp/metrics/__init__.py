"""Closed-loop metrics (paper Sec. IV-C plus station-keeping and solver statistics)."""

from romexp.metrics.closed_loop import REQUIRED_KEYS, closed_loop_cost, compute_metrics, format_table
from romexp.metrics.estimation import estimation_metrics, path_wind_error, rmse_vs_time

__all__ = [
    "REQUIRED_KEYS",
    "closed_loop_cost",
    "compute_metrics",
    "estimation_metrics",
    "format_table",
    "path_wind_error",
    "rmse_vs_time",
]
