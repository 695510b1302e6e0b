"""Helpers of the cluster tests (tests/cluster): a free port and one MLflow tracking server
(``mlflow server`` on 127.0.0.1 with a SQLite store) that the jobs of a sweep log to.

Fixtures (import them into a test module): ``mlflow_server`` (its URL; the server is stopped when
the module's tests are done).
"""

from __future__ import annotations

import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def mlflow_server(tmp_path_factory):
    d = tmp_path_factory.mktemp("mlflow_server")
    port = free_port()
    log = open(d / "server.log", "w")  # noqa: SIM115  (the server's output while it runs; closed below)
    proc = subprocess.Popen(
        [
            str(Path(sys.executable).parent / "mlflow"),
            "server",
            "--backend-store-uri",
            f"sqlite:///{d / 'mlflow.db'}",
            "--artifacts-destination",
            str(d / "artifacts"),
            "--host",
            "127.0.0.1",
            "--port",
            str(port),
            "--workers",
            "1",
        ],
        stdout=log,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    url = f"http://127.0.0.1:{port}"
    try:
        for _ in range(300):
            try:
                if urllib.request.urlopen(url + "/health", timeout=2).status == 200:
                    break
            except OSError:
                time.sleep(0.2)
        else:
            pytest.fail("mlflow server did not start: " + (d / "server.log").read_text()[-2000:])
        yield url
    finally:
        proc.terminate()
        proc.wait(30)
        log.close()


def check_sweep(url: str, sweep_dir: Path, seeds: list[int], launcher: str) -> list:
    """Assert what a sweep over ``seeds`` through ``launcher`` (a class name's ending) left on the
    tracking server at ``url``: one FINISHED parent with the sweep's summary, every job a FINISHED
    child under it, one fit (the other jobs hit the cache), each job's metrics.json. The children."""
    import json

    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=url)
    exp = client.get_experiment_by_name("romexp")
    runs = client.search_runs([exp.experiment_id], max_results=100)
    parents = [x for x in runs if x.data.tags.get("romexp.kind") == "sweep"]
    children = [x for x in runs if x.data.tags.get("romexp.kind") == "job"]
    assert len(parents) == 1 and parents[0].info.status == "FINISHED"
    parent = parents[0]
    assert parent.data.params["sweep.launcher"].endswith(launcher)
    assert sorted(int(x.data.params["seed"]) for x in children) == seeds
    assert all(x.info.status == "FINISHED" for x in children)
    assert {x.data.tags["mlflow.parentRunId"] for x in children} == {parent.info.run_id}
    # the parent's summary from the children, as with any launcher
    assert parent.data.metrics["jobs"] == len(seeds) and parent.data.metrics["jobs_failed"] == 0
    names = {a.path for a in client.list_artifacts(parent.info.run_id)}
    assert {"sweep_summary.md", "sweep_summary.csv", "sweep_runs.csv"} <= names
    # one fit for the sweep: the other jobs loaded it (concurrent ones waited for the first)
    hits = sorted(x.data.tags["romexp.fit_cache"] for x in children)
    assert hits == ["hit"] * (len(seeds) - 1) + ["miss"]
    for j in range(len(seeds)):
        assert json.loads((sweep_dir / str(j) / "metrics.json").read_text())["n_steps"] > 0
    return children
