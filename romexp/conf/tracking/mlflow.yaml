# MLflow tracking. uri: null = embedded SQLite store ${paths.output_dir}/mlflow.db (outputs/mlflow.db); or e.g. http://localhost:5000
_target_: romexp.tracking.mlflow_tracker.MLflowTracker
uri: ${oc.env:MLFLOW_TRACKING_URI,null}
experiment: null   # null: the experiment= preset's name (paper_table, ...), else romexp
run_name: null
enabled: true
root: ${paths.output_dir}   # the embedded store's directory (docs/paths.md)
