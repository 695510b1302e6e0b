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
