"""Sweep throughput: one process (basic launcher) against SLURM jobs (submitit_slurm) or a local
Ray cluster (hydra-ray-launcher), same sweep.

    eval "$(tests/cluster/slurm_local.sh start /tmp/romexp-slurm)"      # a SLURM cluster on this machine
    .venv/bin/python benchmarks/cluster_throughput.py [--jobs 8] [--parallel 2] [--hours 12]
    .venv/bin/python benchmarks/cluster_throughput.py --engine ray      # needs ray (make ray)

Runs ``romexp -m seed=0,...,N-1`` on the default data (``scenario.duration_h=--hours``, the SQP at a
6-h horizon; or ``--experiment strato_48h``, the strato matrix's job, with $ROMEXP_STRATO_DIR),
tracking into a temporary SQLite store, a warm fit cache) with the basic launcher (the
jobs one after the other in one process) and with ``hydra/launcher=submitit_slurm`` (``--parallel``
jobs at a time, one CPU each, every job its own process) or ``hydra/launcher=ray`` on a Ray cluster
of this machine (a head node on 127.0.0.1 with ``--parallel`` CPUs, started and stopped here; Ray
keeps its worker processes from job to job; a sweep of one job per CPU warms them first, as a
long-lived cluster's are), and prints both wall times, the jobs per minute and
the ratio, beside the mean closed-loop time of a job. SLURM needs $SLURM_CONF (the cluster above).
Timings are printed, never asserted (a shared, noisy machine).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
ROMEXP = str(Path(sys.executable).parent / "romexp")
RAY = str(Path(sys.executable).parent / "ray")


def sweep(tmp: Path, tag: str, n: int, hours: float, launcher: list[str], job: list[str]) -> dict:
    out = tmp / tag
    cmd = [
        ROMEXP,
        "-m",
        f"scenario.duration_h={hours:g}",
        *job,
        f"seed={','.join(map(str, range(n)))}",
        f"tracking.root={tmp}",
        f"fit_cache.dir={tmp}/fits",
        f"hydra.sweep.dir={out}",
        *launcher,
    ]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{r.stdout[-2000:]}\n{r.stderr[-3000:]}")
    ms = [json.loads(p.read_text()) for p in sorted(out.glob("*/metrics.json"))]
    assert len(ms) == n, f"{len(ms)} of {n} jobs left metrics.json"
    return {"wall_s": wall, "loop_s": float(np.mean([m["runtime_s"] for m in ms]))}


def children(tmp: Path) -> dict[str, dict[str, int]]:
    """{parent run name: {status: number of its child runs}} in the sweeps' MLflow store."""
    import sqlite3

    (db,) = list(tmp.rglob("mlflow.db"))
    con = sqlite3.connect(db)
    try:
        rows = con.execute(
            "SELECT p.name, c.status FROM runs c JOIN tags t ON t.run_uuid = c.run_uuid "
            "AND t.key = 'mlflow.parentRunId' JOIN runs p ON p.run_uuid = t.value"
        ).fetchall()
    finally:
        con.close()
    out: dict[str, dict[str, int]] = {}
    for parent, status in rows:
        out.setdefault(parent, {}).setdefault(status, 0)
        out[parent][status] += 1
    return out


def ray_cluster(tmp: Path, cpus: int) -> tuple[list[str], dict[str, str]]:
    """Start a Ray head node on 127.0.0.1 (its own auth token, port and temp dir under ``tmp``);
    the launcher's overrides and the environment that reaches it."""
    import secrets
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    token = tmp / "ray-token"
    token.write_text(secrets.token_hex(32))
    env = dict(os.environ, RAY_AUTH_TOKEN_PATH=str(token))
    cmd = [RAY, "start", "--head", "--node-ip-address=127.0.0.1", f"--port={port}", f"--num-cpus={cpus}"]
    cmd += ["--include-dashboard=false", "--disable-usage-stats", f"--temp-dir={tmp / 'ray'}"]
    subprocess.run(cmd, check=True, capture_output=True, env=env)
    os.environ["RAY_AUTH_TOKEN_PATH"] = str(token)  # the sweeps' processes connect with it
    launcher = [
        "hydra/launcher=ray",
        f"+hydra.launcher.ray.init.address=127.0.0.1:{port}",
        "+hydra.launcher.ray.init.object_store_memory=null",  # the plugin's default is refused by a running cluster
        "+hydra.launcher.ray.remote.num_cpus=1",
    ]
    return launcher, env


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--jobs", type=int, default=8)
    ap.add_argument("--parallel", type=int, default=2)
    ap.add_argument("--hours", type=float, default=12.0)
    ap.add_argument("--engine", choices=("slurm", "ray"), default="slurm")
    ap.add_argument(
        "--experiment",
        default=None,
        help="a preset for the jobs (e.g. strato_48h, the strato matrix's job) instead of the default "
        "experiment with the SQP at 6 h",
    )
    a = ap.parse_args(argv)
    job = [f"+experiment={a.experiment}"] if a.experiment else ["planner.horizon_h=6"]
    what = f"+experiment={a.experiment}" if a.experiment else "SQP 6 h"
    if a.engine == "slurm" and not os.environ.get("SLURM_CONF"):
        raise SystemExit('set SLURM_CONF: eval "$(tests/cluster/slurm_local.sh start /tmp/romexp-slurm)"')
    if a.engine == "ray" and not Path(RAY).is_file():
        raise SystemExit(f"{RAY} not found: install Ray into this environment (make ray)")
    slurm = [
        "hydra/launcher=submitit_slurm",
        "hydra.launcher.partition=local",
        "hydra.launcher.cpus_per_task=1",
        "hydra.launcher.mem_gb=2",
        "hydra.launcher.timeout_min=60",
        f"hydra.launcher.array_parallelism={a.parallel}",
    ]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        sweep(tmp, "warm", 1, a.hours, [], job)  # data cache, fit cache, numba cache, store
        res = {"basic (1 process)": sweep(tmp, "basic", a.jobs, a.hours, [], job)}
        if a.engine == "ray":
            launcher, env = ray_cluster(tmp, a.parallel)
            try:
                # a long-lived cluster's workers have imported romexp already: one job per CPU first
                sweep(tmp, "ray-warm", a.parallel, a.hours, launcher, job)
                res[f"ray ({a.parallel} CPUs)"] = sweep(tmp, "ray", a.jobs, a.hours, launcher, job)
            finally:
                subprocess.run([RAY, "stop", "--force"], capture_output=True, env=env)
        else:
            res[f"submitit_slurm ({a.parallel} at a time)"] = sweep(tmp, "slurm", a.jobs, a.hours, slurm, job)
        kids = children(tmp)
    base = next(iter(res.values()))["wall_s"]
    print(f"sweep of {a.jobs} jobs ({a.hours:g}-h scenario, {what}), wall s:")
    for name, r in res.items():
        print(
            f"  {name:<28} {r['wall_s']:7.1f} s  {60 * a.jobs / r['wall_s']:5.1f} jobs/min  "
            f"x{base / r['wall_s']:.2f}  (closed loop {r['loop_s']:.1f} s per job)"
        )
    print("child runs per sweep parent, by status:")
    for parent, states in kids.items():
        print(f"  {parent}: {states}")


if __name__ == "__main__":
    main()
