"""Sweep throughput: one process (basic launcher) against SLURM jobs (submitit_slurm), same sweep.

    eval "$(tests/cluster/slurm_local.sh start /tmp/romexp-slurm)"      # a SLURM cluster on this machine
    .venv/bin/python benchmarks/cluster_throughput.py [--jobs 8] [--parallel 2] [--hours 12]

Runs ``romexp -m seed=0,...,N-1`` on the default data (``scenario.duration_h=--hours``, the SQP at a
6-h horizon, tracking into a temporary SQLite store, a warm fit cache) with the basic launcher (the
jobs one after the other in one process) and with ``hydra/launcher=submitit_slurm`` (``--parallel``
jobs at a time, one CPU each, every job its own process), and prints both wall times, the jobs per
minute and the ratio, beside the mean closed-loop time of a job. Needs $SLURM_CONF (the cluster above).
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


def sweep(tmp: Path, tag: str, n: int, hours: float, launcher: list[str]) -> dict:
    out = tmp / tag
    cmd = [
        ROMEXP,
        "-m",
        f"scenario.duration_h={hours:g}",
        "planner.horizon_h=6",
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


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--jobs", type=int, default=8)
    ap.add_argument("--parallel", type=int, default=2)
    ap.add_argument("--hours", type=float, default=12.0)
    a = ap.parse_args(argv)
    if not os.environ.get("SLURM_CONF"):
        raise SystemExit('set SLURM_CONF: eval "$(tests/cluster/slurm_local.sh start /tmp/romexp-slurm)"')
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
        sweep(tmp, "warm", 1, a.hours, [])  # data cache, fit cache, numba cache, store
        res = {"basic (1 process)": sweep(tmp, "basic", a.jobs, a.hours, [])}
        res[f"submitit_slurm ({a.parallel} at a time)"] = sweep(tmp, "slurm", a.jobs, a.hours, slurm)
        kids = children(tmp)
    base = next(iter(res.values()))["wall_s"]
    print(f"sweep of {a.jobs} jobs ({a.hours:g}-h scenario, SQP 6 h), wall s:")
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
