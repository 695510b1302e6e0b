"""A sweep on a real Ray cluster of this machine (a head node and a worker node on 127.0.0.1,
started and stopped here with ``ray start``/``ray stop``) through Hydra's Ray launcher, logging
from the Ray workers to one MLflow tracking server: one parent, every job a FINISHED child, jobs
run by Ray's worker processes on both nodes, the sweep's summary on the parent, one fit.

Needs Ray and hydra-ray-launcher in the environment (``make ray``); skipped without them.
"""

from __future__ import annotations

import importlib.util
import os
import secrets
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from helpers.cli import FAST, romexp_env, tiny_cache  # noqa: F401  (a fixture)
from helpers.cluster import check_sweep, free_port, mlflow_server  # noqa: F401  (a fixture)

RAY = Path(sys.executable).parent / "ray"
pytestmark = [
    pytest.mark.cli,
    pytest.mark.skipif(
        importlib.util.find_spec("ray") is None
        or importlib.util.find_spec("hydra_plugins.hydra_ray_launcher") is None
        or not RAY.is_file(),
        reason="Ray and hydra-ray-launcher are not installed: make ray",
    ),
]


@pytest.fixture(scope="module")
def ray_cluster():
    """(address, env): a head node and one worker node, one CPU each, with their own auth token."""
    d = Path(tempfile.mkdtemp(prefix="rxray", dir="/tmp"))  # short: Ray's socket paths must fit 107 bytes
    (d / "token").write_text(secrets.token_hex(32))
    env = dict(os.environ, RAY_AUTH_TOKEN_PATH=str(d / "token"), RAY_USAGE_STATS_ENABLED="0")
    port = free_port()
    common = ["--node-ip-address=127.0.0.1", "--num-cpus=1", "--disable-usage-stats"]
    head = [str(RAY), "start", "--head", f"--port={port}", "--include-dashboard=false", f"--temp-dir={d / 't'}"]
    worker = [str(RAY), "start", f"--address=127.0.0.1:{port}"]
    try:
        for cmd in (head + common, worker + common):
            r = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=180)
            assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
        yield f"127.0.0.1:{port}", env
    finally:
        subprocess.run([str(RAY), "stop", "--force"], capture_output=True, env=env, timeout=120)
        shutil.rmtree(d, ignore_errors=True)


def test_sweep_on_ray_logs_children_under_one_parent_on_a_tracking_server(
    ray_cluster, mlflow_server, tmp_path, tiny_cache
):
    address, ray_env = ray_cluster
    root = tmp_path / "root"
    root.mkdir()
    seeds = [0, 1, 2, 3]
    cmd = [
        str(Path(sys.executable).parent / "romexp"),
        "-m",
        "hydra/launcher=ray",
        f"+hydra.launcher.ray.init.address={address}",
        "+hydra.launcher.ray.init.object_store_memory=null",  # the plugin's default is refused by a running cluster
        "+hydra.launcher.ray.remote.num_cpus=1",
        *FAST,
        f"seed={','.join(map(str, seeds))}",
        f"tracking.uri={mlflow_server}",
        f"fit_cache.dir={tmp_path / 'fits'}",
        f"hydra.sweep.dir={root}/multi",
    ]
    env = romexp_env(tiny_cache, RAY_AUTH_TOKEN_PATH=ray_env["RAY_AUTH_TOKEN_PATH"])
    r = subprocess.run(cmd, cwd=root, env=env, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]

    children = check_sweep(mlflow_server, root / "multi", seeds, "RayLauncher")
    # the jobs ran in Ray's worker processes, not in the launching one, on both nodes' CPUs
    pids = {x.data.tags["romexp.pid"] for x in children}
    assert len(pids) >= 2
