"""Closed-loop metrics (paper Sec. IV-C plus station-keeping and solver statistics)."""

from romexp.metrics.closed_loop import REQUIRED_KEYS, closed_loop_cost, compute_metrics, format_table

__all__ = ["REQUIRED_KEYS", "closed_loop_cost", "compute_metrics", "format_table"]
