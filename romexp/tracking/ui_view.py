"""The MLflow UI's runs table as romexp sets it up: a saved view with the key metrics as columns.

MLflow (3.x) shows no metric column in a new runs table (Source, Models and Dataset only) and
keeps a user's column choice in the browser. What the server can hold is a *saved view*: an
experiment tag ``mlflow.sharedViewState.<id>`` whose value is ``{"name", "createdAt",
"updatedAt", "state"}`` with ``state`` the JSON of the runs page's state (columns, filter,
sort). It appears in the page's "Views" menu and opens from a link,
``#/experiments/<id>/runs?viewStateShareKey=<id>``. romexp stores one view, "romexp: runs":
every job and single run (parents of sweeps are left out, so their jobs are not folded under
them), the columns User, the key metrics and the swept config keys, sorted by d_f; and a
second, "romexp: sweeps", of the sweeps' parent runs, which hold each sweep's summary.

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
RUNS_FILTER = "tags.`romexp.kind` != 'sweep'"
# the second view, "romexp: sweeps": the sweeps' parent runs (their summary: description, mean/sem
# metrics per group, sweep_summary.md), which the runs view leaves out, newest first
SWEEPS_VIEW_ID = "romexp-sweeps"
SWEEPS_VIEW_NAME = "romexp: sweeps"
SWEEPS_VIEW_TAG = f"mlflow.sharedViewState.{SWEEPS_VIEW_ID}"
SWEEPS_FILTER = "tags.`romexp.kind` = 'sweep'"
SWEEPS_COLUMNS = (
    "attributes.`User`",
    "params.`sweep.keys`",
    "metrics.`jobs`",
    "metrics.`jobs_failed`",
    "params.`sweep.overrides`",
)


def column(kind: str, key: str) -> str:
    """The UI's column id: ``metrics.`d_f_km```, ``params.`seed```, ``attributes.`User```."""
    return f"{kind}.`{key}`"


def view_columns(swept: Iterable[str] = ()) -> list[str]:
    """User, the key metrics, then one column per swept key (a config group: its component tag)."""
    cols = [column("attributes", "User")] + [column("metrics", m) for m in KEY_METRICS]
    for k in swept:
        k = k.lstrip("+~")
        cols.append(column("params", k) if "." in k or k == "seed" else column("tags", f"romexp.{k}"))
    return list(dict.fromkeys(cols))


def view_tag(columns: list[str], now_ms: int | None = None, created_ms: int | None = None) -> str:
    """The tag value of the saved view with these columns."""
    state = {
        "selectedColumns": columns,
        "searchFilter": RUNS_FILTER,
        "orderByKey": column("metrics", KEY_METRICS[0]),
        "orderByAsc": True,
    }
    now = int(time.time() * 1000) if now_ms is None else int(now_ms)
    return json.dumps({"name": VIEW_NAME, "createdAt": created_ms or now, "updatedAt": now, "state": json.dumps(state)})


def merged_view_tag(existing: str | None, swept: Iterable[str] = ()) -> str:
    """The view with the columns it already had plus those of ``swept`` (earlier sweeps keep theirs)."""
    cols, created = view_columns(swept), None
    if existing:
        try:
            old = json.loads(existing)
            created = old.get("createdAt")
            cols = list(dict.fromkeys(json.loads(old["state"]).get("selectedColumns", []) + cols))
        except (ValueError, KeyError, TypeError):
            pass
    return view_tag(cols, created_ms=created)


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
    state = {
        "selectedColumns": list(SWEEPS_COLUMNS),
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
