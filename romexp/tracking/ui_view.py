"""The MLflow UI's runs table as romexp sets it up: a saved view with the key metrics as columns.

MLflow (3.x) shows no metric column in a new runs table (Source, Models and Dataset only) and
keeps a user's column choice in the browser. What the server can hold is a *saved view*: an
experiment tag ``mlflow.sharedViewState.<id>`` whose value is ``{"name", "createdAt",
"updatedAt", "state"}`` with ``state`` the JSON of the runs page's state (columns, filter,
sort, and from MLflow 3.18 the columns' order and widths). It appears in the page's "Views"
menu and opens from a link, ``#/experiments/<id>/runs?viewStateShareKey=<id>``. romexp stores
one view, "romexp: runs": every run (jobs, single runs, and the sweeps' parents, named
``sweep:...``, after the jobs), the columns the swept config keys then the key metrics, left
to right after the run name, narrower than MLflow's defaults so that they fit at 1440 px, sorted
by d_f; and a second, "romexp: sweeps", of the sweeps' parent runs, which hold each sweep's
summary. (Checked in headless Chromium: ``make ui-check``, docs/sweeps-mlflow.md.)

MLflow 3.x opens an experiment on its GenAI pages unless the UI's global switch is on
"Model training"; ``workflowType=machine_learning`` in the link sets that switch, and the
experiment tag ``mlflow.experimentKind=custom_model_development`` records the experiment type
(read by the experiment's type selector). ``runs_url`` gives the link with both.
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterable

from romexp.tracking.summary import KEY_METRICS

VIEW_ID = "romexp-runs"
VIEW_NAME = "romexp: runs"
VIEW_TAG = f"mlflow.sharedViewState.{VIEW_ID}"
RUNS_FILTER = ""
"""Every run: the jobs, single runs and the sweeps' parents. A parent has none of the key metrics,
so the sort by d_f puts it after the jobs; a sort by a metric (or a filter) also keeps MLflow
from folding a sweep's jobs under their parent (it nests children only when sorted by Created)."""
# the second view, "romexp: sweeps": the sweeps' parent runs (their summary: description, mean/sem
# metrics per group, sweep_summary.md), newest first
SWEEPS_VIEW_ID = "romexp-sweeps"
SWEEPS_VIEW_NAME = "romexp: sweeps"
SWEEPS_VIEW_TAG = f"mlflow.sharedViewState.{SWEEPS_VIEW_ID}"
SWEEPS_FILTER = "tags.`romexp.kind` = 'sweep'"
SWEEPS_COLUMNS = (
    "params.`sweep.keys`",
    "metrics.`jobs`",
    "metrics.`jobs_failed`",
    "params.`sweep.overrides`",
)

# MLflow 3.18's fixed columns (their ids in the runs table): pinned Run Name and Created on the
# left, then Duration; the saved view's columnOrder puts Duration after romexp's columns
RUN_NAME_COLUMN = "attributes.`Run Name`"
CREATED_COLUMN = "runDateAndNestInfo"
DURATION_COLUMN = "duration"
WIDTHS = {RUN_NAME_COLUMN: 170, CREATED_COLUMN: 120, DURATION_COLUMN: 70}
"""Pixels. MLflow's defaults (190, 150, 80, and 100 per metric) leave the key metrics off-screen
at 1440-1600 px; it has no number format for metric columns, so a value shows as many digits as
its column holds (80 px: 194.156...; the full value on hover)."""
METRIC_WIDTH, PARAM_WIDTH, TAG_WIDTH, SEED_WIDTH = 80, 90, 100, 60


def column(kind: str, key: str) -> str:
    """The UI's column id: ``metrics.`d_f_km```, ``params.`seed```, ``attributes.`User```."""
    return f"{kind}.`{key}`"


METRIC_COLUMNS = tuple(column("metrics", m) for m in KEY_METRICS)


def swept_column(key: str) -> str:
    """The column of a swept key: a config key is a param (``params.`planner.horizon_h```), a
    config group its component-name tag (``planner`` -> ``tags.`romexp.planner```)."""
    k = key.lstrip("+~")
    return column("params", k) if "." in k or k == "seed" else column("tags", f"romexp.{k}")


def _width(col: str) -> int:
    if col in WIDTHS:
        return WIDTHS[col]
    if col == column("params", "seed"):
        return SEED_WIDTH
    return {"metrics": METRIC_WIDTH, "params": PARAM_WIDTH, "tags": TAG_WIDTH}.get(col.split(".", 1)[0], 100)


def _seed_last(cols: Iterable[str]) -> list[str]:
    cols = list(dict.fromkeys(cols))
    seed = column("params", "seed")
    return [c for c in cols if c != seed] + ([seed] if seed in cols else [])


def view_columns(swept: Iterable[str] = ()) -> list[str]:
    """The runs view's columns, left to right: the swept keys (seed last), then the key metrics."""
    return _seed_last(swept_column(k) for k in swept) + list(METRIC_COLUMNS)


def view_state(columns: list[str]) -> dict:
    """The runs page state of the view: ``selectedColumns`` (which columns show), ``columnOrder``
    and ``columnWidths`` (MLflow >= 3.18 applies both from a saved view; older versions ignore
    them and show the groups Metrics, Parameters, Tags in that order, keys sorted by name)."""
    order = [RUN_NAME_COLUMN, CREATED_COLUMN, *columns, DURATION_COLUMN]
    return {
        "selectedColumns": list(columns),
        "columnOrder": order,
        "columnWidths": {c: _width(c) for c in order},
        "searchFilter": RUNS_FILTER,
        "orderByKey": column("metrics", KEY_METRICS[0]),
        "orderByAsc": True,
    }


def view_tag(columns: list[str], now_ms: int | None = None, created_ms: int | None = None) -> str:
    """The tag value of the saved view with these columns (``view_columns``)."""
    now = int(time.time() * 1000) if now_ms is None else int(now_ms)
    return json.dumps(
        {"name": VIEW_NAME, "createdAt": created_ms or now, "updatedAt": now, "state": json.dumps(view_state(columns))}
    )


def merged_view_tag(existing: str | None, swept: Iterable[str] = ()) -> str:
    """The view with the swept columns it already had plus those of ``swept`` (earlier sweeps keep
    theirs), laid out anew (a view written by an older romexp gets the current layout)."""
    old_cols: list[str] = []
    created = None
    if existing:
        try:
            old = json.loads(existing)
            created = old.get("createdAt")
            old_cols = list(json.loads(old["state"]).get("selectedColumns", []))
        except (ValueError, KeyError, TypeError, AttributeError):
            old_cols = []
    kept = [c for c in old_cols if c.split(".", 1)[0] in ("params", "tags")]  # the swept keys' columns
    swept_cols = _seed_last(kept + [swept_column(k) for k in swept])
    return view_tag(swept_cols + list(METRIC_COLUMNS), created_ms=created)


def runs_url(base: str, experiment_id: str) -> str:
    """The runs table of the experiment in romexp's view, the UI on 'Model training'."""
    return (
        f"{base.rstrip('/')}/#/experiments/{experiment_id}/runs?workflowType=machine_learning"
        f"&viewStateShareKey={VIEW_ID}"
    )


def run_url(base: str, experiment_id: str, run_id: str) -> str:
    """One run's page, the UI on 'Model training' (not the GenAI pages MLflow 3 opens by default)."""
    return f"{base.rstrip('/')}/#/experiments/{experiment_id}/runs/{run_id}?workflowType=machine_learning"


def sweeps_view_tag(now_ms: int | None = None) -> str:
    """The tag value of the saved view of the sweeps' parents ("romexp: sweeps", newest first)."""
    order = [RUN_NAME_COLUMN, CREATED_COLUMN, *SWEEPS_COLUMNS, DURATION_COLUMN]
    widths = {c: _width(c) for c in order}
    widths[column("params", "sweep.overrides")] = 420
    state = {
        "selectedColumns": list(SWEEPS_COLUMNS),
        "columnOrder": order,
        "columnWidths": widths,
        "searchFilter": SWEEPS_FILTER,
        "orderByKey": "attributes.start_time",
        "orderByAsc": False,
    }
    now = int(time.time() * 1000) if now_ms is None else int(now_ms)
    return json.dumps({"name": SWEEPS_VIEW_NAME, "createdAt": now, "updatedAt": now, "state": json.dumps(state)})


def sweeps_url(base: str, experiment_id: str) -> str:
    """The sweeps' parent runs (their summaries) in the view "romexp: sweeps", on 'Model training'."""
    return (
        f"{base.rstrip('/')}/#/experiments/{experiment_id}/runs?workflowType=machine_learning"
        f"&viewStateShareKey={SWEEPS_VIEW_ID}"
    )
