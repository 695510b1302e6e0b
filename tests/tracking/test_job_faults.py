"""Faults of jobs and of the tracking store, through the ``romexp`` command.

- a sweep job that raises at run time (an injected planner failing in ``setup``, after its run
  opened) ends FAILED with the reason; one failing when its components are built (before any
  run exists) is found by its error.txt; the other jobs finish; the summary names both; the
  command exits non-zero;
- a job killed with SIGKILL leaves its run RUNNING; the next start on the store marks it FAILED;
- an unreachable tracking server is reported at start, within seconds, exit code non-zero,
  for a single run and for a sweep.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import textwrap
import time
from pathlib import Path

from helpers.cli import (
    FAST,
    all_runs,
    client,
    romexp_cmd,
    romexp_env,
    run_romexp,
    seed_store,
    split_runs,
    store_template,  # noqa: F401  (a fixture)
    store_uri,
    tiny_cache,  # noqa: F401  (a fixture)
)

PLANNERS = '''
import os, time
from pathlib import Path
from romexp.planners.baselines import HoldPlanner


class FailingPlanner(HoldPlanner):
    """Hold, but fail when built (seed == build_fail_seed) or in setup (seed == fail_seed)."""

    def __init__(self, seed=0, fail_seed=-1, build_fail_seed=-1, **kw):
        if seed == build_fail_seed:
            raise ValueError(f"injected build failure (seed {seed})")
        super().__init__(**kw)
        self.seed, self.fail_seed = seed, fail_seed

    def setup(self, context, wind=None):
        if self.seed == self.fail_seed:
            raise RuntimeError(f"injected failure in setup (seed {self.seed})")
        super().setup(context, wind)


class SlowPlanner(HoldPlanner):
    """Announce itself in ``marker`` (the job's MLflow run exists by then), then hang."""

    def __init__(self, marker="", **kw):
        super().__init__(**kw)
        self.marker = marker

    def setup(self, context, wind=None):
        Path(self.marker).write_text(str(os.getpid()))
        time.sleep(300)
'''


def _planners(tmp_path) -> Path:
    mod = tmp_path / "pymod"
    mod.mkdir()
    (mod / "romexp_fault_planners.py").write_text(textwrap.dedent(PLANNERS))
    return mod


def test_failing_jobs_in_a_sweep(tmp_path, tiny_cache, store_template):
    root = seed_store(tmp_path / "store", store_template)
    args = [
        "-m",
        *FAST,
        "planner=hold",
        "planner._target_=romexp_fault_planners.FailingPlanner",
        "+planner.seed=${seed}",
        "+planner.fail_seed=2",
        "+planner.build_fail_seed=3",
        "seed=1,2,3,4",
        "hydra/launcher=joblib",
        "hydra.launcher.n_jobs=2",
    ]
    r = run_romexp(args, root, tiny_cache, pythonpath=_planners(tmp_path))
    assert r.returncode != 0
    assert r.stderr.strip().splitlines()[-1] == "2 of 4 sweep jobs failed: seed=2, seed=3"
    assert "[romexp] job 1 (seed=2) failed: RuntimeError: injected failure in setup (seed 2)" in r.stdout
    assert (
        "[romexp] job 2 (seed=3) failed: ConfigError: planner (romexp_fault_planners.FailingPlanner): "
        "injected build failure (seed 3)"
    ) in r.stdout

    parents, children = split_runs(all_runs(root))
    runs = {c.info.run_name: c for c in children}
    assert set(runs) == {"seed=1", "seed=2", "seed=4"}  # seed=3 never got to open its run
    bad = runs.pop("seed=2")
    assert bad.info.status == "FAILED"
    assert bad.data.tags["romexp.error"] == "RuntimeError: injected failure in setup (seed 2)"
    for run in runs.values():  # the others are untouched
        assert run.info.status == "FINISHED"
        local = json.loads((Path(run.data.tags["romexp.run_dir"]) / "metrics.json").read_text())
        assert {k: run.data.metrics[k] for k in local if math.isfinite(local[k])} == {
            k: v for k, v in local.items() if math.isfinite(v)
        }
        assert local["u_rms_mps"] == 0.0  # the hold planner ran
    for num, err in (("1", "RuntimeError: injected failure in setup"), ("2", "injected build failure")):
        assert err in (root / "multi" / num / "error.txt").read_text()

    [parent] = parents
    assert parent.info.status == "FAILED" and {k: v for k, v in parent.data.metrics.items() if "/" not in k} == {
        "jobs": 4.0,
        "jobs_failed": 2.0,
    }
    md = Path(client(root).download_artifacts(parent.info.run_id, "sweep_summary.md", str(tmp_path))).read_text()
    assert "4 jobs, 2 failed" in md
    assert "- seed=2 (FAILED): RuntimeError: injected failure in setup (seed 2)" in md
    assert (
        "- seed=3 (no run): romexp.errors.ConfigError: planner (romexp_fault_planners.FailingPlanner): "
        "injected build failure (seed 3)"
    ) in md
    assert "| 2 |" in md  # the table covers the 2 finished runs


def test_killed_job_leaves_running_run_marked_failed_at_next_start(tmp_path, tiny_cache, store_template):
    from romexp.tracking import MLflowTracker

    root = seed_store(tmp_path / "store", store_template)
    marker = tmp_path / "planning"
    args = [*FAST, "planner=hold", "planner._target_=romexp_fault_planners.SlowPlanner", f"+planner.marker={marker}"]
    proc = subprocess.Popen(
        romexp_cmd(args, root),
        cwd=root,
        env=romexp_env(tiny_cache, _planners(tmp_path)),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.time() + 120
        while not marker.exists():
            assert proc.poll() is None, proc.stderr.read()[-3000:]
            assert time.time() < deadline, "the job never reached planning"
            time.sleep(0.05)
        assert int(marker.read_text()) == proc.pid
        [run] = all_runs(root)
        assert run.info.status == "RUNNING" and run.data.tags["romexp.pid"] == str(proc.pid)
        os.kill(proc.pid, signal.SIGKILL)
        assert proc.wait(timeout=30) == -signal.SIGKILL
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stderr.close()
    assert all_runs(root)[0].info.status == "RUNNING"  # nobody closed it
    nxt = MLflowTracker(uri=store_uri(root), root=str(root), run_name="next")
    nxt.start({})
    nxt.end()
    old = client(root).get_run(run.info.run_id)
    assert old.info.status == "FAILED"
    assert old.data.tags["romexp.failure"] == f"process {proc.pid} ended without closing the run"


def test_unreachable_tracking_server_reported_at_start(tmp_path, tiny_cache):
    msg = (
        "tracking.uri='http://127.0.0.1:9': cannot reach the MLflow store (MlflowException: "
        "API request to http://127.0.0.1:9/api/2.0/mlflow/experiments/get-by-name failed"
    )
    cases = {
        "single": [*FAST, "tracking.uri=http://127.0.0.1:9"],
        "sweep": ["-m", *FAST, "seed=1,2", "tracking.uri=http://127.0.0.1:9"],
    }
    procs = {
        k: subprocess.Popen(
            romexp_cmd(a, tmp_path / k),
            cwd=tmp_path,
            env=romexp_env(tmp_path / "cache"),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for k, a in cases.items()
    }
    outs = {k: p.communicate(timeout=120) for k, p in procs.items()}
    for k, p in procs.items():
        assert p.returncode != 0, k
        assert msg in outs[k][1], outs[k][1][-2000:]
        assert "start the server, fix the URI, or set tracking.enabled=false" in outs[k][1]
    # reported at start: before any data was made (no wall-clock bound: the machine may be loaded)
    assert not (tmp_path / "cache").exists()
    assert not (tmp_path / "sweep" / "multi").exists()  # no sweep job was launched


def test_failing_job_without_tracking_still_exits_non_zero(tmp_path, tiny_cache):
    args = [
        "-m",
        *FAST,
        "tracking=none",
        "planner=hold",
        "planner._target_=romexp_fault_planners.FailingPlanner",
        "+planner.seed=${seed}",
        "+planner.fail_seed=2",
        "seed=1,2",
    ]
    r = run_romexp(args, tmp_path / "root", tiny_cache, pythonpath=_planners(tmp_path), tracked=False)
    assert r.returncode != 0
    assert r.stderr.strip().splitlines()[-1] == "1 of 2 sweep jobs failed: seed=2"
    assert "- seed=2: RuntimeError: injected failure in setup (seed 2)" in r.stdout
    assert (tmp_path / "root" / "multi" / "0" / "metrics.json").exists()  # seed=1 finished
    assert not (tmp_path / "root" / "mlflow.db").exists()
