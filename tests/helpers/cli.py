"""Helpers for tests that run the ``romexp`` command in a subprocess (tiny jobs, a tmp store).

Fixtures (import them into a test module): ``tiny_cache`` (one data cache for the session, so
the tiny Navier-Stokes set is generated once) and ``store_template`` (an initialized MLflow
SQLite store, copied into a test's root by ``seed_store`` to skip MLflow's ~3 s migrations).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

# the tiny default experiment of the CLI tests (seconds per run)
TINY = [
    "data.nx=8",
    "data.ny=8",
    "data.nz=8",
    "data.spinup_h=12",
    "data.train_days=0.5",
    "data.test_hours=4",
    "data.gap_h=1",
    "data.progress=false",
    "scenario.duration_h=1",
    "planner.horizon_h=0.5",
    "flow_model.n_modes=4",
]
FAST = [*TINY, "figures=false", "skill.enabled=false"]
BIN = Path(sys.executable).parent
TIMING_KEYS = ("runtime_s", "data_time_s", "fit_time_s", "jit_compile_s", "job_time_s", "overhead_s")  # + solve_*_ms


def is_timing(key: str) -> bool:
    return key in TIMING_KEYS or (key.startswith("solve_") and key.endswith("_ms"))


def romexp_env(cache: Path, pythonpath: Path | None = None, **extra) -> dict:
    env = dict(os.environ, ROMEXP_CACHE_DIR=str(cache), MPLBACKEND="Agg", **extra)
    for k in ("MLFLOW_TRACKING_URI", "ROMEXP_PARENT_RUN_ID", "ROMEXP_SWEEP_KEYS"):
        env.pop(k, None)
    if pythonpath is not None:
        env["PYTHONPATH"] = os.pathsep.join([str(pythonpath), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    return env


def romexp_cmd(args, root: Path, tracked: bool = True) -> list[str]:
    """``romexp <args>`` with its store (``tracking.root``, unless ``tracked=False``, as for
    tracking=none), run and sweep directories under ``root``."""
    return [
        str(BIN / "romexp"),
        *args,
        *([f"tracking.root={root}"] if tracked else []),
        f"hydra.run.dir={root}/run",
        f"hydra.sweep.dir={root}/multi",
    ]


def run_romexp(
    args, root: Path, cache: Path, timeout: float = 300, pythonpath: Path | None = None, tracked: bool = True, **env
) -> subprocess.CompletedProcess:
    root.mkdir(parents=True, exist_ok=True)
    return subprocess.run(
        romexp_cmd(args, root, tracked),
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=root,
        env=romexp_env(cache, pythonpath, **env),
    )


def store_uri(root: Path) -> str:
    return f"sqlite:///{root / 'mlflow.db'}"


def client(root: Path):
    from mlflow.tracking import MlflowClient

    return MlflowClient(tracking_uri=store_uri(root))


def all_runs(root: Path, experiment: str = "romexp"):
    c = client(root)
    exp = c.get_experiment_by_name(experiment)
    return [] if exp is None else c.search_runs([exp.experiment_id], max_results=1000)


def split_runs(runs):
    """(parents, children) of a sweep's runs."""
    parents = [r for r in runs if r.data.tags.get("romexp.kind") == "sweep"]
    return parents, [r for r in runs if r.data.tags.get("romexp.kind") != "sweep"]


@pytest.fixture(scope="session")
def tiny_cache(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("tiny_cache")


@pytest.fixture(scope="session")
def store_template(tmp_path_factory) -> Path:
    """An MLflow SQLite store with its tables and no romexp experiment yet."""
    root = tmp_path_factory.mktemp("store_template")
    client(root).search_experiments()
    return root / "mlflow.db"


def seed_store(root: Path, template: Path) -> Path:
    """A tracking root holding a copy of the initialized (empty) store."""
    root.mkdir(parents=True, exist_ok=True)
    shutil.copy(template, root / "mlflow.db")
    return root
