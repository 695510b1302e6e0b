"""Experiment tracking at the edge of the pipeline (MLflow)."""

from romexp.tracking.mlflow_tracker import MLflowTracker, flatten_config

__all__ = ["MLflowTracker", "flatten_config"]
