"""A sweep on a real SLURM cluster (slurmctld + slurmd + munged on 127.0.0.1, started and stopped
here by tests/cluster/slurm_local.sh) through Hydra's submitit_slurm launcher, logging from the SLURM
jobs to one MLflow tracking server (``mlflow server``, also started here): one parent, every job a
FINISHED child in its own SLURM job and process, the sweep's summary on the parent, and the fit
cache shared by the jobs (one fit).

Heavy and needs the Debian packages slurm-wlm and munge: run by ``make test-cluster``
(ROMEXP_CLUSTER_TESTS=1), skipped otherwise.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from helpers.cli import FAST, romexp_env, tiny_cache  # noqa: F401  (a fixture)
from helpers.cluster import check_sweep, free_port, mlflow_server  # noqa: F401  (a fixture)

HERE = Path(__file__).resolve().parent
pytestmark = pytest.mark.skipif(
    os.environ.get("ROMEXP_CLUSTER_TESTS") != "1" or shutil.which("slurmctld", path="/usr/sbin:/usr/bin") is None,
    reason="cluster test: make test-cluster (ROMEXP_CLUSTER_TESTS=1) with slurm-wlm and munge installed",
)


@pytest.fixture(scope="module")
def slurm(tmp_path_factory):
    d = Path(os.environ.get("ROMEXP_SLURM_DIR") or tmp_path_factory.mktemp("slurm"))
    script = str(HERE / "slurm_local.sh")
    env = dict(os.environ, ROMEXP_SLURMCTLD_PORT=str(free_port()))
    r = subprocess.run([script, "start", str(d)], capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    try:
        yield d / "slurm.conf"
    finally:
        subprocess.run([script, "stop", str(d)], capture_output=True, timeout=60)


def test_sweep_on_slurm_logs_children_under_one_parent_on_a_tracking_server(slurm, mlflow_server, tmp_path, tiny_cache):
    root = tmp_path / "root"
    root.mkdir()
    seeds = [0, 1, 2, 3]
    cmd = [
        str(Path(sys.executable).parent / "romexp"),
        "-m",
        "hydra/launcher=submitit_slurm",
        "hydra.launcher.partition=local",
        "hydra.launcher.cpus_per_task=1",
        "hydra.launcher.mem_gb=1",
        "hydra.launcher.timeout_min=20",
        "hydra.launcher.array_parallelism=2",
        *FAST,
        f"seed={','.join(map(str, seeds))}",
        f"tracking.uri={mlflow_server}",
        f"fit_cache.dir={tmp_path / 'fits'}",
        f"hydra.sweep.dir={root}/multi",
    ]
    env = romexp_env(tiny_cache, SLURM_CONF=str(slurm))
    r = subprocess.run(cmd, cwd=root, env=env, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]

    children = check_sweep(mlflow_server, root / "multi", seeds, "SlurmLauncher")
    # each job in its own process, launched by SLURM (submitit's per-job folders hold the job ids)
    assert len({x.data.tags["romexp.pid"] for x in children}) == len(seeds)
    job_ids = {p.name.split("_")[0] for p in (root / "multi" / ".submitit").iterdir() if p.is_dir()}
    assert job_ids and all(j.isdigit() for j in job_ids)
