import json

import numpy as np
import pytest

from romexp.tracking import MLflowTracker, flatten_config
from romexp.tracking.mlflow_tracker import MAX_PARAM_LEN
from romexp.tracking.summary import is_series


def test_flatten_shortens_long_values_visibly():
    flat = flatten_config({"a": {"b": 1, "c": [1, 2]}, "long": "x" * 2000})
    assert flat["a.b"] == "1" and flat["a.c"] == "[1, 2]"
    assert len(flat["long"]) == MAX_PARAM_LEN and flat["long"].endswith("...[2000 chars]")


@pytest.mark.slow
def test_run_logged_to_sqlite_and_failed_status(tmp_path):
    from mlflow.tracking import MlflowClient

    uri = f"sqlite:///{tmp_path / 'm.db'}"
    tr = MLflowTracker(uri=uri, experiment="t", run_name="ok", root=str(tmp_path))
    rid = tr.start({"planner": {"horizon_h": 6}}, tags={"romexp.planner": "sqp"})
    tr.log_metrics({"d_f_km": 12.5, "nan_is_skipped": float("nan")})
    tr.log_series({"distance_km": np.arange(1500.0)})
    f = tmp_path / "metrics.json"
    f.write_text(json.dumps({"d_f_km": 12.5}))
    tr.log_artifact(f)
    tr.end("FINISHED")
    c = MlflowClient(tracking_uri=uri)
    run = c.get_run(rid)
    assert run.info.status == "FINISHED"
    assert run.data.params["planner.horizon_h"] == "6"
    assert run.data.metrics["d_f_km"] == 12.5
    assert run.data.tags["romexp.planner"] == "sqp"
    hist = c.get_metric_history(rid, "series/distance_km")
    assert len(hist) == 1500 and sorted(h.step for h in hist)[-1] == 1499
    # MLflow's run page makes a chart section of each key prefix before '/' and shows the named
    # sections before "Model metrics": the series first, then the single values (none has a '/')
    assert set(run.data.metrics) == {"d_f_km", "series/distance_km"}
    assert is_series("series/distance_km") and is_series("series.distance_km") and not is_series("d_f_km")
    assert [a.path for a in c.list_artifacts(rid)] == ["environment.txt", "metrics.json"]

    tr2 = MLflowTracker(uri=uri, experiment="t", run_name="bad", root=str(tmp_path))
    rid2 = tr2.start({})
    tr2.end("FAILED")
    assert c.get_run(rid2).info.status == "FAILED"


def test_unreachable_server_reported_at_start():
    tr = MLflowTracker(uri="http://127.0.0.1:9", experiment="t")
    with pytest.raises(ConnectionError, match=r"tracking\.uri"):
        tr.start({})
