# No tracking (metrics.json and the run directory are still written).
_target_: romexp.tracking.mlflow_tracker.MLflowTracker
enabled: false
