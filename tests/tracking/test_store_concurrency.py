"""Many jobs logging to one embedded SQLite store at once lose nothing.

1. A joblib sweep of 8 tiny jobs over 2 workers on a fresh store: 8 FINISHED child runs, each
   with every metric of its metrics.json, every param of its config, its series and artifacts.
2. Two processes opening a fresh (empty) store at the same instant: MLflow creates the tables by
   running its migrations on first use and does not serialize that between processes (without
   the tracker's lock one of two such processes failed every time, with 'duplicate column name:
   step'); both succeed and both runs are there.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time
from pathlib import Path

from omegaconf import OmegaConf

from helpers.cli import FAST, all_runs, client, run_romexp, split_runs, store_uri, tiny_cache  # noqa: F401
from romexp.tracking import flatten_config
from romexp.tracking.summary import is_series


def test_eight_parallel_jobs_on_a_fresh_sqlite_store_lose_nothing(tmp_path, tiny_cache):
    root = tmp_path / "store"  # no mlflow.db yet: the sweep's parent run creates it
    r = run_romexp(
        ["-m", *FAST, "planner.horizon_h=0.5,1", "seed=0,1,2,3", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2"],
        root,
        tiny_cache,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    assert "locked" not in r.stderr.lower() and "Traceback" not in r.stderr
    parents, children = split_runs(all_runs(root))
    assert len(parents) == 1 and {k: v for k, v in parents[0].data.metrics.items() if "/" not in k} == {
        "jobs": 8.0,
        "jobs_failed": 0.0,
    }
    assert len(children) == 8 and len({r.info.run_name for r in children}) == 8
    assert len({r.data.tags["romexp.pid"] for r in children}) == 2  # both workers logged
    c = client(root)
    for run in children:
        assert run.info.status == "FINISHED" and run.data.tags["mlflow.parentRunId"] == parents[0].info.run_id
        run_dir = Path(run.data.tags["romexp.run_dir"])
        local = json.loads((run_dir / "metrics.json").read_text())
        finite = {k: v for k, v in local.items() if math.isfinite(v)}
        assert {k for k in run.data.metrics if not is_series(k)} == set(finite)
        assert all(run.data.metrics[k] == finite[k] for k in finite)
        params = flatten_config(OmegaConf.to_container(OmegaConf.load(run_dir / "config.yaml")))
        assert run.data.params == params
        for series in ("distance_km", "altitude_km", "u_z_mps", "field_rmse_mps", "solve_time_ms"):
            assert len(c.get_metric_history(run.info.run_id, f"series/{series}")) == local["n_steps"]
        assert {a.path for a in c.list_artifacts(run.info.run_id)} == {
            "metrics.json",
            "config.yaml",
            "trajectory.nc",
            "environment.txt",
        }


OPEN = """
import sys, time
from pathlib import Path
from romexp.tracking import MLflowTracker
uri, root, who = sys.argv[1], Path(sys.argv[2]), sys.argv[3]
(root / f"ready.{who}").touch()            # imported; wait for the others
while not (root / "go").exists():
    time.sleep(0.001)
tr = MLflowTracker(uri=uri, experiment="race", root=str(root))
rid = tr.start({"who": who})
tr.log_metrics({"x": float(who)})
tr.end("FINISHED")
"""


def test_simultaneous_first_use_of_a_fresh_store(tmp_path):
    uri = store_uri(tmp_path)
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", OPEN, uri, str(tmp_path), str(i)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for i in range(2)
    ]
    deadline = time.time() + 120
    while len(list(tmp_path.glob("ready.*"))) < 2 and time.time() < deadline and all(p.poll() is None for p in procs):
        time.sleep(0.01)
    (tmp_path / "go").touch()  # both open the empty store at once
    outs = [p.communicate(timeout=120) for p in procs]
    assert [p.returncode for p in procs] == [0] * 2, "\n".join(e[-1500:] for _, e in outs)
    runs = all_runs(tmp_path, experiment="race")
    assert sorted(r.data.params["who"] for r in runs) == ["0", "1"]
    assert all(r.info.status == "FINISHED" and r.data.metrics["x"] == float(r.data.params["who"]) for r in runs)
