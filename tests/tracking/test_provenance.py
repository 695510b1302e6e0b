"""Provenance (versions, kernel path, source tags), experiment names, short run names, the UI view."""

import json

import numpy as np
import pandas as pd
import pytest

from helpers.cli import seed_store, store_template  # noqa: F401  (an initialized store: no migrations)
from romexp.tracking.mlflow_tracker import MLflowTracker, experiment_name, preset_experiment
from romexp.tracking.provenance import environment_text, kernel_tag, source_tags, version_tags
from romexp.tracking.summary import aggregate, group_metrics, plot_axes
from romexp.tracking.sweep import job_name, short_keys
from romexp.tracking.ui_view import VIEW_TAG, merged_view_tag, runs_url, sweeps_view_tag, view_columns, view_tag


def test_environment_lists_installed_versions_and_kernel_path():
    from romexp import kernels

    text = environment_text()
    lines = text.splitlines()
    assert f"numpy=={np.__version__}" in lines and f"pandas=={pd.__version__}" in lines
    assert lines[0].startswith("# python ") and f"# kernels {kernel_tag()}" in lines
    assert not any(line.lower().startswith("romexp==") for line in lines)  # not on an index: the git commit says it
    assert version_tags()["romexp.version.numpy"] == np.__version__
    assert json.loads(kernel_tag()) == kernels.info() and kernels.info()["kernels"] in ("numba", "python")
    tags = source_tags()
    assert tags["mlflow.source.type"] == "LOCAL" and tags["mlflow.source.name"] == "romexp" and tags["mlflow.user"]


def test_experiment_name_configured_preset_or_romexp():
    assert experiment_name("mine") == "mine"
    assert experiment_name(None) == "romexp"  # outside a Hydra job
    assert preset_experiment(None) == "romexp"
    assert preset_experiment("paper_table") == "paper_table"
    assert preset_experiment("[paper_era5,paper_table]") == "paper_era5+paper_table"
    assert preset_experiment(["paper_era5", "paper_table"]) == "paper_era5+paper_table"


def test_short_run_names():
    assert short_keys(["planner.horizon_h", "seed"]) == {"planner.horizon_h": "h", "seed": "seed"}
    assert short_keys(["data.nx", "flow_model.nx", "planner"]) == {
        "data.nx": "data.nx",
        "flow_model.nx": "flow_model.nx",
        "planner": "planner",
    }
    assert job_name(["planner.horizon_h=6", "seed=2", "data.nx=8"], ["planner.horizon_h", "seed"]) == "h=6,seed=2"
    assert job_name(["+planner=rti", "seed=0"], ["planner"]) == "planner=rti"
    assert job_name(["data.nx=8"], ["seed"]) is None


def test_group_metrics_mean_and_sem_per_group():
    df = pd.DataFrame(
        {
            "planner.horizon_h": ["6", "6", "6", "1.5"],
            "romexp.planner": ["sqp"] * 4,
            "twr50": [0.2, 0.4, 0.9, 0.1],
            "d_f_km": [1.0, 2.0, 3.0, 4.0],
        }
    )
    agg = aggregate(df, ["planner.horizon_h"], metrics=("twr50", "d_f_km"))
    m = group_metrics(agg, ["planner.horizon_h"], {"planner.horizon_h": "h"}, metrics=("twr50", "d_f_km"))
    x = np.array([0.2, 0.4, 0.9])
    assert m["twr50_mean/h_6"] == pytest.approx(x.mean())
    assert m["twr50_sem/h_6"] == pytest.approx(x.std(ddof=1) / np.sqrt(3))
    assert m["d_f_km_mean/h_1.5"] == 4.0 and "d_f_km_sem/h_1.5" not in m  # one run: no sem
    two = aggregate(df, ["romexp.planner", "planner.horizon_h"], metrics=("twr50",))
    keys = group_metrics(
        two,
        ["romexp.planner", "planner.horizon_h"],
        {"romexp.planner": "planner", "planner.horizon_h": "h"},
        metrics=("twr50",),
    )
    assert set(keys) >= {"twr50_mean/planner_sqp h_6", "twr50_mean/planner_sqp h_1.5"}


def test_plot_axes_numeric_categorical_and_seed_only():
    df = pd.DataFrame(
        {
            "planner.horizon_h": ["1", "2"] * 2,
            "romexp.planner": ["sqp", "sqp", "rti", "rti"],
            "seed": ["0", "0", "1", "1"],
        }
    )
    assert plot_axes(df, ["planner.horizon_h", "romexp.planner"], ["planner.horizon_h", "planner"]) == (
        "planner.horizon_h",
        "romexp.planner",
    )
    assert plot_axes(df[df["romexp.planner"] == "sqp"], ["romexp.planner"], ["seed"]) == ("seed", None)
    assert plot_axes(df, ["romexp.planner"], ["planner"]) == ("romexp.planner", None)
    # planner=sqp,rti seed=0,1,2: the planner on x, never the seed (the replicates of each point)
    assert plot_axes(df, ["romexp.planner", "seed"], ["planner", "seed"]) == ("romexp.planner", None)


def test_sweep_plot_of_categories_is_points_with_mean_and_sem(tmp_path):
    from romexp.plots import plot_sweep

    df = pd.DataFrame(
        {
            "romexp.planner": ["sqp", "rti", "sqp", "rti", "sqp", "rti"],
            "seed": [0, 0, 1, 1, 2, 2],
            "d_f_km": [1.0, 2.0, 3.0, 4.0, 5.0, 9.0],
        }
    )
    path, fig = plot_sweep(df, x="romexp.planner", metrics=("d_f_km",), path=tmp_path / "s.png", return_fig=True)
    assert path.is_file()
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["rti", "sqp"]
    (bars,) = ax.containers  # one errorbar: the means and their SEM
    mean_line = bars.lines[0]
    assert mean_line.get_linestyle() == "None"  # markers only: categories are not joined by a line
    assert list(mean_line.get_xdata()) == [0.0, 1.0] and list(mean_line.get_ydata()) == [5.0, 3.0]
    rti, sqp = np.array([2.0, 4.0, 9.0]), np.array([1.0, 3.0, 5.0])
    seg = bars.lines[2][0].get_segments()
    sem = [s[1, 1] - s[0, 1] for s in seg]
    np.testing.assert_allclose(sem, 2 * np.array([rti.std(ddof=1), sqp.std(ddof=1)]) / np.sqrt(3))
    # the runs themselves as dots beside each mean (hollow markers, no line)
    dots = [ln for ln in ax.lines if ln is not mean_line and len(ln.get_xdata()) == 6]
    assert len(dots) == 1 and dots[0].get_linestyle() == "None"
    np.testing.assert_allclose(np.sort(dots[0].get_ydata()), np.sort(df.d_f_km))
    assert "mean ± SEM over 3 runs" in fig._suptitle.get_text()


def test_sweep_plot_over_seeds_only_is_categorical_in_seed_order(tmp_path):
    from romexp.plots import plot_sweep

    df = pd.DataFrame({"seed": [10, 2, 1], "d_f_km": [3.0, 2.0, 1.0]})
    _, fig = plot_sweep(df, x="seed", metrics=("d_f_km",), path=tmp_path / "s.png", return_fig=True)
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["1", "2", "10"]  # numeric order, evenly spaced
    (bars,) = ax.containers
    assert bars.lines[0].get_linestyle() == "None" and list(bars.lines[0].get_ydata()) == [1.0, 2.0, 3.0]
    assert "one run per point" in fig._suptitle.get_text()


def test_view_columns_swept_values_then_key_metrics_in_order_and_width():
    cols = view_columns(["seed", "planner.horizon_h", "planner"])
    metrics = ["d_f_km", "twr50", "gamma_bar", "u_rms_mps", "j_cl", "runtime_s"]
    # the swept values first (seed last: the replicate), then the key metrics; no User column
    assert cols == ["params.`planner.horizon_h`", "tags.`romexp.planner`", "params.`seed`"] + [
        f"metrics.`{m}`" for m in metrics
    ]
    state = json.loads(json.loads(view_tag(cols))["state"])
    assert state["selectedColumns"] == cols
    # MLflow 3.18 applies columnOrder across its column groups (checked in Chromium, make ui-check):
    # the run name and Created stay pinned left, Duration moves after romexp's columns
    assert state["columnOrder"] == ["attributes.`Run Name`", "runDateAndNestInfo", *cols, "duration"]
    widths = state["columnWidths"]
    assert set(widths) == set(state["columnOrder"]) and all(widths[f"metrics.`{m}`"] == 80 for m in metrics)
    # at 1440 px, beside MLflow's 222-px sidebar and its 73-px checkbox column, the three swept keys
    # and the six metrics fit (measured in Chromium: the table spans x = 222..1416 at 1440 px)
    assert 73 + sum(widths.values()) - widths["duration"] <= 1416 - 222
    assert state["orderByKey"] == "metrics.`d_f_km`" and state["orderByAsc"] is True and state["searchFilter"] == ""


def test_view_merge_keeps_earlier_sweeps_columns_and_relayouts_old_views():
    first = json.loads(merged_view_tag(None, ["seed"]))
    merged = json.loads(merged_view_tag(json.dumps(first), ["flow_model.n_modes"]))
    got = json.loads(merged["state"])["selectedColumns"]
    assert got[:2] == ["params.`flow_model.n_modes`", "params.`seed`"] and got[2] == "metrics.`d_f_km`"
    assert merged["createdAt"] == first["createdAt"]
    # a view stored by romexp <= 0.2 (User and the metrics first, a filter hiding the parents)
    old_state = {
        "selectedColumns": ["attributes.`User`", "metrics.`d_f_km`", "params.`seed`", "tags.`romexp.planner`"],
        "searchFilter": "tags.`romexp.kind` != 'sweep'",
    }
    old = json.dumps({"name": "romexp: runs", "createdAt": 5, "updatedAt": 5, "state": json.dumps(old_state)})
    state = json.loads(json.loads(merged_view_tag(old, ["planner.horizon_h"]))["state"])
    assert state["selectedColumns"][:3] == ["tags.`romexp.planner`", "params.`planner.horizon_h`", "params.`seed`"]
    assert "attributes.`User`" not in state["selectedColumns"] and state["searchFilter"] == ""
    assert json.loads(merged_view_tag("not json", ["seed"]))["name"] == "romexp: runs"
    assert (
        runs_url("http://h:5000/", "3")
        == "http://h:5000/#/experiments/3/runs?workflowType=machine_learning&viewStateShareKey=romexp-runs"
    )


def test_sweeps_view_columns_in_order():
    state = json.loads(json.loads(sweeps_view_tag())["state"])
    assert state["columnOrder"] == [
        "attributes.`Run Name`",
        "runDateAndNestInfo",
        "params.`sweep.keys`",
        "metrics.`jobs`",
        "metrics.`jobs_failed`",
        "params.`sweep.overrides`",
        "duration",
    ]
    assert state["columnWidths"]["params.`sweep.overrides`"] > 300 and state["orderByAsc"] is False


def test_tracker_sets_kind_view_and_description(tmp_path, store_template):
    from mlflow.tracking import MlflowClient

    seed_store(tmp_path, store_template)
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    tr = MLflowTracker(uri=uri, experiment="t", run_name="one", root=str(tmp_path))
    rid = tr.start({"seed": 0})
    tr.set_description("| a |\n|---|\n| 1 |")
    tr.end()
    c = MlflowClient(tracking_uri=uri)
    exp = c.get_experiment_by_name("t")
    assert exp.tags["mlflow.experimentKind"] == "custom_model_development" and VIEW_TAG in exp.tags
    run = c.get_run(rid)
    assert run.data.tags["mlflow.note.content"].startswith("| a |") and run.data.tags["romexp.kind"] == "run"
    assert "environment.txt" in {a.path for a in c.list_artifacts(rid)}
    # an experiment made without them (an older romexp) gets both when a run starts
    c.create_experiment("old", artifact_location=(tmp_path / "old").as_uri())
    MLflowTracker(uri=uri, experiment="old", root=str(tmp_path)).start({})
    old = c.get_experiment_by_name("old")
    assert old.tags["mlflow.experimentKind"] == "custom_model_development" and VIEW_TAG in old.tags
    # the second saved view finds the sweeps' parents (their summaries), which the first shows after the jobs
    from romexp.tracking.ui_view import SWEEPS_FILTER, SWEEPS_VIEW_TAG, sweeps_url

    for e in (exp, old):
        view = json.loads(e.tags[SWEEPS_VIEW_TAG])
        assert view["name"] == "romexp: sweeps" and json.loads(view["state"])["searchFilter"] == SWEEPS_FILTER
    parent = MLflowTracker(uri=uri, experiment="t", run_name="sweep:seed", root=str(tmp_path))
    pid = parent.start({}, tags={"romexp.kind": "sweep"})
    parent.end()
    assert [r.info.run_id for r in c.search_runs([exp.experiment_id], filter_string=SWEEPS_FILTER)] == [pid]
    assert sweeps_url("http://h:5000", "3").endswith("workflowType=machine_learning&viewStateShareKey=romexp-sweeps")
    # a single run's link opens its page in model-training mode
    assert tr.ui_link()[0] == (
        f"MLflow run: http://127.0.0.1:5000/#/experiments/{exp.experiment_id}/runs/{rid}?workflowType=machine_learning"
    )


def test_figures_and_skill_default_single_run_on_sweep_off(monkeypatch):
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    from romexp.experiment import per_run_extra

    assert per_run_extra(None) is True and per_run_extra(False) is False and per_run_extra(True) is True

    class Fake:
        def __init__(self, mode):
            self.mode = mode

    monkeypatch.setattr(HydraConfig, "get", staticmethod(lambda: Fake(RunMode.MULTIRUN)))
    assert per_run_extra(None) is False and per_run_extra(True) is True
    monkeypatch.setattr(HydraConfig, "get", staticmethod(lambda: Fake(RunMode.RUN)))
    assert per_run_extra(None) is True
