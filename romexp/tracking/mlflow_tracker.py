"""One MLflow run per job: params, final metrics, per-step series, artifacts.

The default store is an embedded SQLite database ``outputs/mlflow.db`` (artifacts under
``outputs/mlartifacts``), relative to the directory romexp is started from; ``uri`` may name
any MLflow tracking URI (``http://host:5000`` for a shared server). The store is checked when
the run starts, so an unreachable server is reported before any work is done.

The experiment is ``experiment`` when set (``tracking.experiment=name``), else the name of the
``experiment=`` preset the job was composed with (``paper_table``; ``paper_era5+paper_table``
for a list), else ``romexp``. Every run carries MLflow's source/user tags, the versions of the
key packages (``romexp.version.*``), the kernel path (``romexp.kernels``) and the artifact
``environment.txt`` (every installed package, ``romexp.tracking.provenance``).
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from romexp.errors import TrackingStoreError
from romexp.tracking.provenance import environment_text, git_commit, kernel_tag, source_tags, version_tags
from romexp.tracking.summary import SERIES_PREFIX
from romexp.tracking.ui_view import (
    SWEEPS_VIEW_TAG,
    VIEW_TAG,
    merged_view_tag,
    run_url,
    sweeps_view_tag,
    view_columns,
    view_tag,
)

MAX_PARAM_LEN = 500  # the smallest limit across MLflow versions and stores
EXPERIMENT_KIND = {"mlflow.experimentKind": "custom_model_development"}
"""MLflow 3's experiment type: a classical ML experiment (runs), not a GenAI app (traces)."""


def flatten_config(cfg: Mapping[str, Any], prefix: str = "") -> dict[str, str]:
    """Nested mapping -> {'a.b.c': 'value'}; values longer than MLflow's limit are shortened
    with a trailing '...[N chars]' marker so nothing is dropped silently."""
    out: dict[str, str] = {}
    for k, v in cfg.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(flatten_config(v, key + "."))
        else:
            s = json.dumps(v) if isinstance(v, (list, tuple)) else str(v)
            if len(s) > MAX_PARAM_LEN:
                tail = f"...[{len(s)} chars]"
                s = s[: MAX_PARAM_LEN - len(tail)] + tail
            out[key] = s
    return out


def default_uri(root: str | os.PathLike = "outputs") -> str:
    return f"sqlite:///{Path(root).resolve() / 'mlflow.db'}"


@contextlib.contextmanager
def _store_init_lock(uri: str):
    """For a SQLite store: create its folder and lock ``<db>.lock`` while MLflow opens it.

    MLflow's SqlAlchemyStore runs its schema migrations when it first opens an empty database
    and does not serialize that between processes: parallel first jobs fail with 'table ...
    already exists' / 'duplicate column name'. A store without tables is opened under an
    exclusive lock; an initialized one under a shared lock (no waiting, except for a process
    that is still creating the tables). Other URIs (a server) need no lock.
    """
    if not uri.startswith("sqlite:///"):
        yield
        return
    db = Path(uri[len("sqlite:///") :])
    db.parent.mkdir(parents=True, exist_ok=True)
    try:
        import fcntl
    except ImportError:  # Windows: no flock; MLflow's own behaviour
        yield
        return
    with open(db.with_name(db.name + ".lock"), "a") as fh:
        fcntl.flock(fh, fcntl.LOCK_SH if _has_tables(db) else fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def _has_tables(db: Path) -> bool:
    """True when the SQLite file exists and holds MLflow's schema-version table."""
    import sqlite3

    if not db.is_file() or db.stat().st_size == 0:
        return False
    try:
        with contextlib.closing(sqlite3.connect(f"{db.as_uri()}?mode=ro", uri=True, timeout=30)) as con:
            return con.execute("SELECT count(*) FROM sqlite_master WHERE name = 'alembic_version'").fetchone()[0] > 0
    except sqlite3.Error:
        return False


def experiment_name(configured: str | None = None) -> str:
    """``configured`` if given, else the job's ``experiment=`` preset(s) (Hydra's choice), else 'romexp'."""
    if configured:
        return str(configured)
    try:
        from hydra.core.hydra_config import HydraConfig

        from romexp.presets import preset_choice

        hc = HydraConfig.get()
        return preset_experiment(preset_choice(hc.runtime.choices, hc.overrides.task))
    except Exception:  # not inside a Hydra job
        return "romexp"


def preset_experiment(choice) -> str:
    """The experiment name of a preset choice: 'paper_table', '[paper_era5,paper_table]' -> 'paper_era5+paper_table'."""
    if choice is None:
        return "romexp"
    items = list(choice) if isinstance(choice, (list, tuple)) else str(choice).strip("[]").split(",")
    items = [str(i).strip().strip("'\"") for i in items if str(i).strip()]
    return "+".join(items) or "romexp"


END_REASON_TAG = "romexp.end_reason"
_OPEN: dict[int, MLflowTracker] = {}  # runs this process started and has not ended, oldest first


_CLIENTS: dict[str, Any] = {}
_EXPERIMENTS: dict[tuple[str, str], str] = {}
"""(store URI, experiment name) -> id of the experiments this process has checked (tags, dead runs)."""


def _client(uri: str):
    """One ``MlflowClient`` per store URI and process: creating one is costly (the store's engine
    and schema check), which a sweep's jobs in one process would otherwise pay each time."""
    from mlflow.tracking import MlflowClient

    if uri not in _CLIENTS:
        _CLIENTS[uri] = MlflowClient(tracking_uri=uri)
    return _CLIENTS[uri]


def end_open_runs(status: str, reason: str) -> list[str]:
    """End every run this process opened and did not end, newest first (a sweep's jobs before
    their parent): after an interrupt (KILLED) or an error outside the jobs (FAILED). Their ids."""
    ended = []
    for tracker in reversed(list(_OPEN.values())):
        try:
            tracker.end(status, reason)
            ended.append(tracker.run_id_)
        except Exception:  # the store is gone: the next start marks the run FAILED (_mark_dead_runs)
            _OPEN.pop(id(tracker), None)
    return ended


class MLflowTracker:
    """Logs one job to MLflow. ``enabled=False`` turns tracking off (nothing is imported)."""

    def __init__(
        self,
        uri: str | None = None,
        experiment: str | None = None,
        run_name: str | None = None,
        enabled: bool = True,
        root: str = "outputs",
        series_batch: int = 900,
        retries: int = 8,
    ):
        self.uri = uri
        self.experiment = experiment
        self.run_name = run_name
        self.enabled = enabled
        self.root = root
        self.series_batch = series_batch
        self.retries = retries

    # -- lifecycle -----------------------------------------------------------------------
    def start(self, params: Mapping[str, Any], tags: Mapping[str, str] | None = None) -> str | None:
        """Open the run (checking the store first); returns its id."""
        if not self.enabled:
            return None

        self.experiment_ = experiment_name(self.experiment)
        os.environ.setdefault("MLFLOW_HTTP_REQUEST_MAX_RETRIES", "1")
        os.environ.setdefault("MLFLOW_HTTP_REQUEST_TIMEOUT", "10")
        uri = self.uri or default_uri(self.root)
        self.uri_ = uri
        try:
            with _store_init_lock(uri):
                # for a SQLite store this creates the tables (MLflow's migrations) on first use:
                # serialized, or concurrent first jobs break each other's migrations
                self.client_ = _client(uri)
            known = _EXPERIMENTS.get((uri, self.experiment_))
            exp = None if known else self._retry(self.client_.get_experiment_by_name, self.experiment_)
        except Exception as exc:
            raise TrackingStoreError(
                f"tracking.uri={uri!r}: cannot reach the MLflow store ({type(exc).__name__}: "
                f"{exc}); start the server, fix the URI, or set tracking.enabled=false"
            ) from exc
        if known:  # checked by an earlier job of this process (a sweep's jobs in one process)
            exp_id = known
        elif exp is None:
            loc = None
            if uri.startswith("sqlite:"):
                loc = (Path(self.root).resolve() / "mlartifacts" / self.experiment_).as_uri()
            try:
                exp_id = self._retry(
                    self.client_.create_experiment,
                    self.experiment_,
                    artifact_location=loc,
                    tags={**EXPERIMENT_KIND, VIEW_TAG: view_tag(view_columns()), SWEEPS_VIEW_TAG: sweeps_view_tag()},
                )
            except Exception:  # created concurrently by another job
                exp_id = self._retry(self.client_.get_experiment_by_name, self.experiment_).experiment_id
        else:
            exp_id = exp.experiment_id
            missing = {k: v for k, v in EXPERIMENT_KIND.items() if exp.tags.get(k) != v}
            if VIEW_TAG not in exp.tags:  # an experiment made by an older romexp, or by hand
                missing[VIEW_TAG] = view_tag(view_columns())
            if SWEEPS_VIEW_TAG not in exp.tags:
                missing[SWEEPS_VIEW_TAG] = sweeps_view_tag()
            for k, v in missing.items():
                self._retry(self.client_.set_experiment_tag, exp_id, k, v)
        self.experiment_id_ = exp_id
        if not known:  # once per process and experiment: a sweep's later jobs skip the search
            self._mark_dead_runs(exp_id)
            _EXPERIMENTS[(uri, self.experiment_)] = exp_id
        all_tags = {
            **source_tags(),
            **version_tags(),
            "romexp.kernels": kernel_tag(),
            "romexp.git_commit": git_commit(),
            "romexp.host": socket.gethostname(),
            "romexp.pid": str(os.getpid()),
            **(tags or {}),
        }
        parent = os.environ.get("ROMEXP_PARENT_RUN_ID")
        all_tags.setdefault("romexp.kind", "job" if parent else "run")  # 'sweep' for a sweep's parent
        if parent:
            all_tags["mlflow.parentRunId"] = parent
        run = self._retry(self.client_.create_run, exp_id, run_name=self.run_name, tags=all_tags)
        self.run_id_ = run.info.run_id
        _OPEN[id(self)] = self
        self.log_params(params)
        self._retry(self.client_.log_text, self.run_id_, environment_text(), "environment.txt")
        return self.run_id_

    def _mark_dead_runs(self, exp_id: str) -> None:
        """Runs of this host left RUNNING by a process that no longer exists (a killed job) -> FAILED."""
        host = socket.gethostname()
        try:
            stale = self.client_.search_runs([exp_id], filter_string="attributes.status = 'RUNNING'", max_results=500)
        except Exception:
            return
        for run in stale:
            tags = run.data.tags
            if tags.get("romexp.host") != host or not tags.get("romexp.pid", "").isdigit():
                continue
            pid = int(tags["romexp.pid"])
            try:
                os.kill(pid, 0)
                continue
            except ProcessLookupError:
                pass
            except PermissionError:
                continue
            self._retry(
                self.client_.set_tag, run.info.run_id, "romexp.failure", f"process {pid} ended without closing the run"
            )
            self._retry(self.client_.set_terminated, run.info.run_id, status="FAILED")

    def ui_link(self) -> list[str]:
        """Lines naming the run's page in the MLflow UI (and how to open the UI on a local store);
        [] when tracking is off or no run was started."""
        if not self.enabled or getattr(self, "run_id_", None) is None:
            return []
        uri = self.uri_
        server = uri if uri.startswith("http") else "http://127.0.0.1:5000"  # make ui's address
        lines = [f"MLflow run: {run_url(server, self.experiment_id_, self.run_id_)}"]
        if not uri.startswith("http"):
            lines.append(f"  (open the UI first: mlflow ui --backend-store-uri {uri} --port 5000)")
        return lines

    def end(self, status: str = "FINISHED", reason: str | None = None) -> None:
        """Close the run: FINISHED, FAILED or KILLED (interrupted); ``reason`` -> tag romexp.end_reason."""
        if self.enabled and getattr(self, "run_id_", None):
            _OPEN.pop(id(self), None)
            if reason:
                self._retry(self.client_.set_tag, self.run_id_, END_REASON_TAG, str(reason)[:5000])
            self._retry(self.client_.set_terminated, self.run_id_, status=status)

    def _retry(self, fn, *args, **kwargs):
        """SQLite raises 'database is locked' under concurrent writers: back off and retry."""
        delay = 0.2
        for attempt in range(self.retries + 1):
            try:
                return fn(*args, **kwargs)
            except Exception as exc:
                msg = str(exc).lower()
                if attempt == self.retries or not ("locked" in msg or "busy" in msg or "unique constraint" in msg):
                    raise
                time.sleep(delay * (1 + np.random.default_rng().random()))
                delay = min(delay * 2, 5.0)

    # -- logging -------------------------------------------------------------------------
    def log_params(self, params: Mapping[str, Any]) -> None:
        if not self.enabled:
            return
        from mlflow.entities import Param

        flat = flatten_config(params)
        items = [Param(k, v) for k, v in flat.items()]
        for i in range(0, len(items), 90):
            self._retry(self.client_.log_batch, self.run_id_, params=items[i : i + 90])

    def log_metrics(self, metrics: Mapping[str, float]) -> None:
        if not self.enabled:
            return
        from mlflow.entities import Metric

        ts = int(time.time() * 1000)
        items = [Metric(k, float(v), ts, 0) for k, v in metrics.items() if np.isfinite(float(v))]
        for i in range(0, len(items), self.series_batch):
            self._retry(self.client_.log_batch, self.run_id_, metrics=items[i : i + self.series_batch])

    def log_series(self, series: Mapping[str, np.ndarray]) -> None:
        """Per-step series as metrics ``series/<name>`` (step = sampling index), logged in batches."""
        if not self.enabled:
            return
        from mlflow.entities import Metric

        ts = int(time.time() * 1000)
        items = [
            Metric(f"{SERIES_PREFIX}{k}", float(v), ts, int(i))
            for k, vals in series.items()
            for i, v in enumerate(np.asarray(vals, float))
            if np.isfinite(v)
        ]
        for i in range(0, len(items), self.series_batch):
            self._retry(self.client_.log_batch, self.run_id_, metrics=items[i : i + self.series_batch])

    def log_results(
        self, metrics: Mapping[str, float], series: Mapping[str, np.ndarray], tags: Mapping[str, str] | None = None
    ) -> None:
        """A job's results in as few store calls as MLflow's batch limits allow: the tags, the
        final metrics and the per-step series (``series/<name>``, step = sampling index) in
        ``log_batch`` calls of at most ``series_batch`` metrics (one call for a short job)."""
        if not self.enabled:
            return
        from mlflow.entities import Metric, RunTag

        ts = int(time.time() * 1000)
        items = [Metric(k, float(v), ts, 0) for k, v in metrics.items() if np.isfinite(float(v))]
        items += [
            Metric(f"{SERIES_PREFIX}{k}", float(v), ts, int(i))
            for k, vals in series.items()
            for i, v in enumerate(np.asarray(vals, float))
            if np.isfinite(v)
        ]
        tag_items = [RunTag(k, str(v)) for k, v in (tags or {}).items()]
        step = max(1, min(self.series_batch, 1000 - len(tag_items[:100])))
        first = True
        for i in range(0, max(len(items), 1), step):
            self._retry(
                self.client_.log_batch,
                self.run_id_,
                metrics=items[i : i + step],
                tags=tag_items[:100] if first else [],
            )
            first = False
        for i in range(100, len(tag_items), 100):
            self._retry(self.client_.log_batch, self.run_id_, tags=tag_items[i : i + 100])

    def log_artifact(self, path: str | os.PathLike, subdir: str | None = None) -> None:
        if self.enabled:
            self._retry(self.client_.log_artifact, self.run_id_, str(path), subdir)

    def add_view_columns(self, swept) -> None:
        """Add the swept config keys as columns of the experiment's saved runs view (romexp.tracking.ui_view)."""
        if self.enabled:
            exp = self._retry(self.client_.get_experiment, self.experiment_id_)
            self._retry(
                self.client_.set_experiment_tag,
                self.experiment_id_,
                VIEW_TAG,
                merged_view_tag(exp.tags.get(VIEW_TAG), swept),
            )

    def set_description(self, markdown: str) -> None:
        """The run's description in the UI (MLflow's ``mlflow.note.content`` tag, markdown)."""
        self.set_tags({"mlflow.note.content": markdown})

    def set_tags(self, tags: Mapping[str, str]) -> None:
        """Tags in ``log_batch`` calls of 100 (MLflow's limit), not one call each."""
        if self.enabled:
            from mlflow.entities import RunTag

            items = [RunTag(k, str(v)) for k, v in tags.items()]
            for i in range(0, len(items), 100):
                self._retry(self.client_.log_batch, self.run_id_, tags=items[i : i + 100])
