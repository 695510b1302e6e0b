"""Sweeps through the joblib launcher: one parent run, named child runs, the summary, the report,
and the paper's Table I preset.

One subprocess runs two tiny sweeps with ``hydra/launcher=joblib hydra.launcher.n_jobs=2`` one
after the other in the same process, as the ``romexp`` command does (``romexp.app.main``):
A, the 2 x 2 grid planner.horizon_h=0.5,1 x seed=1,2 into store A; then B, seed=3,4 into
store B. loky reuses the worker processes of A for B, so B also checks that a worker started
for an earlier sweep logs under the new parent (the parent id travels in each job's config,
``hydra.job.env_set``, not in the environment the worker inherited when it was spawned).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from helpers.cli import (
    TINY,
    all_runs,
    client,
    romexp_env,
    seed_store,
    split_runs,
    store_template,  # noqa: F401  (a fixture)
    store_uri,
    tiny_cache,  # noqa: F401  (a fixture)
)
from romexp.tracking.mlflow_tracker import git_commit
from romexp.tracking.summary import TABLE_METRICS

SCRIPT = """
import sys
from romexp.app import main

for argv in {argvs!r}:
    sys.argv = ["romexp", *argv]
    main()
"""
NAMES_A = {"h=0.5,seed=1", "h=0.5,seed=2", "h=1,seed=1", "h=1,seed=2"}
JOB_ARTIFACTS = {"metrics.json", "config.yaml", "trajectory.nc", "environment.txt"}  # no figures, no skill in sweeps


@pytest.fixture(scope="module")
def sweeps(tmp_path_factory, tiny_cache, store_template):
    tmp = tmp_path_factory.mktemp("sweeps")
    a, b = seed_store(tmp / "A", store_template), seed_store(tmp / "B", store_template)
    common = [*TINY, "hydra/launcher=joblib", "hydra.launcher.n_jobs=2"]  # figures/skill: the sweep defaults
    argvs = [
        ["-m", *common, "planner.horizon_h=0.5,1", "seed=1,2", f"tracking.root={a}", f"hydra.sweep.dir={a}/multi"],
        ["-m", *common, "seed=3,4", f"tracking.root={b}", f"hydra.sweep.dir={b}/multi"],
    ]
    r = subprocess.run(
        [sys.executable, "-c", SCRIPT.format(argvs=argvs)],
        capture_output=True,
        text=True,
        cwd=tmp,
        env=romexp_env(tiny_cache),
        timeout=300,
    )
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
    return {"A": a, "B": b, "stdout": r.stdout, "stderr": r.stderr}


def _metrics_json(run) -> dict:
    return json.loads((Path(run.data.tags["romexp.run_dir"]) / "metrics.json").read_text())


@pytest.mark.cli
def test_one_parent_four_named_children_with_their_metrics(sweeps):
    parents, children = split_runs(all_runs(sweeps["A"]))
    assert len(parents) == 1 and len(children) == 4
    parent = parents[0]
    assert parent.info.status == "FINISHED" and parent.info.run_name == "sweep:h,seed"
    assert parent.data.metrics["jobs"] == 4.0 and parent.data.metrics["jobs_failed"] == 0.0
    assert parent.data.params["sweep.keys"] == "planner.horizon_h,seed"
    assert {r.info.run_name for r in children} == NAMES_A  # only what differs
    c = client(sweeps["A"])
    for run in children:
        assert run.info.status == "FINISHED"
        assert run.data.tags["mlflow.parentRunId"] == parent.info.run_id
        h, s = (kv.split("=")[1] for kv in run.info.run_name.split(","))
        assert run.data.params["planner.horizon_h"] == h and run.data.params["seed"] == s
        local = _metrics_json(run)
        finite = {k: v for k, v in local.items() if math.isfinite(v)}
        assert {k: run.data.metrics[k] for k in finite} == pytest.approx(finite, rel=1e-12)
        assert len(c.get_metric_history(run.info.run_id, "series/distance_km")) == local["n_steps"] == 6
        assert {a.path for a in c.list_artifacts(run.info.run_id)} == JOB_ARTIFACTS
        assert run.data.tags["romexp.kind"] == "job" and run.data.tags["mlflow.source.type"] == "LOCAL"


@pytest.mark.cli
def test_parent_holds_summary_table_and_plot(sweeps, tmp_path):
    parents, children = split_runs(all_runs(sweeps["A"]))
    c = client(sweeps["A"])
    pid = parents[0].info.run_id
    assert {a.path for a in c.list_artifacts(pid)} == {
        "sweep_summary.csv",
        "sweep_summary.md",
        "sweep_metrics.png",
        "sweep_runs.csv",
        "environment.txt",
    }
    summary = pd.read_csv(c.download_artifacts(pid, "sweep_summary.csv", str(tmp_path)))
    assert list(summary["planner.horizon_h"]) == [0.5, 1.0] and list(summary["n_runs"]) == [2, 2]
    for _, row in summary.iterrows():
        h = row["planner.horizon_h"]
        vals = [r.data.metrics["d_f_km"] for r in children if float(r.data.params["planner.horizon_h"]) == h]
        assert row["d_f_km_mean"] == pytest.approx(np.mean(vals))
        assert row["d_f_km_std"] == pytest.approx(np.std(vals, ddof=1))
    md = Path(c.download_artifacts(pid, "sweep_summary.md", str(tmp_path))).read_text()
    assert "4 jobs, 0 failed" in md and "| planner.horizon_h | d_f_km |" in md and "Failed" not in md
    png = Path(c.download_artifacts(pid, "sweep_metrics.png", str(tmp_path)))
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 5000
    assert "4 jobs, 0 failed" in sweeps["stdout"]  # printed at the end of the sweep


@pytest.mark.cli
def test_parent_id_crosses_to_loky_workers_also_reused_ones(sweeps):
    pa, ca = split_runs(all_runs(sweeps["A"]))
    pb, cb = split_runs(all_runs(sweeps["B"]))
    launcher_pid = pa[0].data.tags["romexp.pid"]
    assert pb[0].data.tags["romexp.pid"] == launcher_pid  # one process ran both sweeps
    workers_a = {r.data.tags["romexp.pid"] for r in ca}
    workers_b = {r.data.tags["romexp.pid"] for r in cb}
    assert launcher_pid not in workers_a | workers_b  # the jobs ran in joblib's worker processes
    assert 1 <= len(workers_a) <= 2
    assert workers_b <= workers_a  # B ran in A's (reused) workers ...
    assert {r.data.tags["mlflow.parentRunId"] for r in cb} == {pb[0].info.run_id}  # ... under B's parent
    assert {r.info.run_name for r in cb} == {"seed=3", "seed=4"}


@pytest.mark.cli
def test_everything_users_filter_by_is_a_param_or_tag(sweeps):
    c = client(sweeps["A"])
    exp = c.get_experiment_by_name("romexp").experiment_id
    commit = git_commit()  # HEAD of the checkout romexp runs from
    assert commit != "unknown" or not (Path(__file__).parents[1] / ".git").exists()
    flt = (
        "params.`planner.horizon_h` = '0.5' and params.seed = '2' and tags.`romexp.planner` = 'sqp' "
        "and tags.`romexp.flow_model` = 'pod_galerkin' and tags.`romexp.estimator` = 'ekf' "
        "and tags.`romexp.data` = 'navier_stokes' and tags.`romexp.scenario` = 'station_keeping' "
        "and tags.`romexp.horizon_h` = '0.5' and tags.`romexp.seed` = '2' "
        f"and tags.`romexp.git_commit` = '{commit}' "
        "and params.`data._target_` = 'romexp.data.synthetic.NavierStokesSource' "
        "and attributes.status = 'FINISHED' and metrics.d_f_km > 0"
    )
    hits = c.search_runs([exp], filter_string=flt)
    assert [r.info.run_name for r in hits] == ["h=0.5,seed=2"]


@pytest.mark.cli
def test_report_reproduces_the_runs_mean_and_std(sweeps, tmp_path, capsys, monkeypatch):
    from romexp.report import main as report

    _, children = split_runs(all_runs(sweeps["A"]))
    out = tmp_path / "table.csv"
    assert report(["--uri", store_uri(sweeps["A"]), "--by", "planner.horizon_h", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    table = pd.read_csv(out)
    assert list(table["planner.horizon_h"]) == [0.5, 1.0]
    for _, row in table.iterrows():
        runs = [r for r in children if float(r.data.params["planner.horizon_h"]) == row["planner.horizon_h"]]
        assert row["n_runs"] == 2
        for m in TABLE_METRICS:
            vals = [r.data.metrics[m] for r in runs]
            assert row[f"{m}_mean"] == pytest.approx(np.mean(vals), rel=1e-12, abs=1e-15)
            assert row[f"{m}_std"] == pytest.approx(np.std(vals, ddof=1), rel=1e-9, abs=1e-15)
        mu, sd = row["d_f_km_mean"], row["d_f_km_std"]
        assert f"| {row['planner.horizon_h']:g} | {mu:.3g} ± {sd:.2g} |" in printed
    assert "(4 runs; table written to" in printed
    # a config group groups by its component name; the default URI follows MLFLOW_TRACKING_URI
    monkeypatch.setenv("MLFLOW_TRACKING_URI", store_uri(sweeps["A"]))
    assert report(["--by", "planner", "--out", str(tmp_path / "t2.csv")]) == 0
    t2 = pd.read_csv(tmp_path / "t2.csv")
    assert list(t2["romexp.planner"]) == ["sqp"] and list(t2["n_runs"]) == [4]
    # --stat sem prints the standard error of the mean over the runs of a group
    assert report(["--by", "planner.horizon_h", "--stat", "sem", "--out", str(tmp_path / "t4.csv")]) == 0
    printed = capsys.readouterr().out
    for _, row in table.iterrows():
        sem = row["d_f_km_std"] / np.sqrt(row["n_runs"])
        assert f"| {row['planner.horizon_h']:g} | {row['d_f_km_mean']:.3g} ± {sem:.2g} |" in printed
    with pytest.raises(SystemExit, match="no tracking store at"):
        report(["--uri", store_uri(tmp_path / "nowhere"), "--out", str(tmp_path / "t3.csv")])
    assert not (tmp_path / "nowhere").exists()


# -- the paper's Table I preset ----------------------------------------------------------------


def _compose(overrides):
    """The config with its hydra node as ``romexp -m <overrides>`` composes it (sweeps allowed)."""
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.types import RunMode

    from romexp.app import CONF_DIR

    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        return (
            GlobalHydra.instance()
            .config_loader()
            .load_configuration("config", overrides=list(overrides), run_mode=RunMode.MULTIRUN)
        )


def _jobs(cfg, cli=()):
    """The jobs Hydra's basic sweeper makes of the preset's grid and command-line overrides."""
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser

    lines = [f"{k}={v}" for k, v in cfg.hydra.sweeper.params.items()] + list(cli)
    [batch] = BasicSweeper.split_arguments(OverridesParser.create().parse_overrides(lines), None)
    return [dict(o.split("=", 1) for o in job) for job in batch]


def test_paper_table_preset_is_the_papers_grid():
    from romexp.experiment import build
    from romexp.tracking.sweep import _swept_keys

    cfg = _compose(["experiment=paper_table"])
    assert (cfg.scenario.duration_h, cfg.scenario.dt_min) == (24.0, 10.0)
    assert cfg.data._target_ == "romexp.data.synthetic.NavierStokesSource"  # the default data
    jobs = _jobs(cfg)
    assert len(jobs) == 12
    assert sorted({float(j["planner.horizon_h"]) for j in jobs}) == [1.5, 3.0, 6.0, 12.0]
    assert sorted({int(j["seed"]) for j in jobs}) == [0, 1, 2]
    assert _swept_keys(cfg) == ["planner.horizon_h", "seed"]
    build(cfg)
    # the command line wins over the grid: one seed, two horizons
    cli = ["planner.horizon_h=1.5,6", "seed=0"]
    assert len(_jobs(cfg, cli)) == 2
    assert _swept_keys(_compose(["experiment=paper_table", *cli])) == ["planner.horizon_h"]


@pytest.mark.parametrize(
    "overrides",
    [
        ["experiment=paper_table", "data=era5", "data.paths=[/data/era5/a.nc,/data/era5/b.nc]"],
        ["experiment=[paper_era5,paper_table]", "data.paths=[/data/era5/a.nc]"],
    ],
)
def test_paper_table_on_era5_composes(overrides):
    from romexp.experiment import build

    cfg = _compose(overrides)
    assert cfg.data._target_ == "romexp.data.era5.ERA5Source"
    assert cfg.data.paths[0] == "/data/era5/a.nc"
    assert (cfg.scenario.duration_h, cfg.scenario.dt_min) == (24.0, 10.0)
    assert len(_jobs(cfg)) == 12
    build(cfg)  # constructs (the files are read only at load)
    if "paper_era5" in overrides[0]:
        assert list(cfg.data.area) == [50.0, -82.0, 48.0, -80.0] and cfg.scenario.n_sensors == 7


def test_sweep_keys_ignore_lists_and_see_group_sweeps():
    from romexp.tracking.sweep import _swept_keys, job_name

    cfg = _compose(["data=era5", "data.paths=[/a.nc,/b.nc]", "planner=sqp,rti", "seed=range(3)", "planner.horizon_h=6"])
    assert _swept_keys(cfg) == ["planner", "seed"]
    assert (
        job_name(["data.paths=[/a.nc,/b.nc]", "planner=rti", "seed=2", "planner.horizon_h=6"], ["planner", "seed"])
        == "planner=rti,seed=2"
    )


# -- what the MLflow UI shows --------------------------------------------------------------------


@pytest.mark.cli
def test_parent_metrics_per_group_and_description(sweeps):
    parents, children = split_runs(all_runs(sweeps["A"]))
    parent = parents[0]
    for h in (0.5, 1.0):
        vals = np.array([r.data.metrics["twr50"] for r in children if float(r.data.params["planner.horizon_h"]) == h])
        d_f = np.array([r.data.metrics["d_f_km"] for r in children if float(r.data.params["planner.horizon_h"]) == h])
        assert parent.data.metrics[f"d_f_km_mean/h_{h:g}"] == pytest.approx(d_f.mean(), rel=1e-12)
        assert parent.data.metrics[f"d_f_km_sem/h_{h:g}"] == pytest.approx(d_f.std(ddof=1) / np.sqrt(2), rel=1e-9)
        assert parent.data.metrics[f"twr50_mean/h_{h:g}"] == pytest.approx(vals.mean(), abs=1e-15)
    note = parent.data.tags["mlflow.note.content"]
    assert note.startswith("# sweep:h,seed (romexp)") and "4 jobs, 0 failed" in note
    assert "| planner.horizon_h | d_f_km |" in note and "`romexp -m " in note and "planner.horizon_h=0.5,1" in note
    # seed-only sweep B: grouped by the planner, and it gets its plot
    pb, cb = split_runs(all_runs(sweeps["B"]))
    assert pb[0].info.run_name == "sweep:seed"
    assert pb[0].data.metrics["d_f_km_mean/planner_sqp"] == pytest.approx(
        np.mean([r.data.metrics["d_f_km"] for r in cb])
    )
    assert "sweep_metrics.png" in {a.path for a in client(sweeps["B"]).list_artifacts(pb[0].info.run_id)}
    assert "plot not drawn" not in sweeps["stdout"]


@pytest.mark.cli
def test_experiment_kind_and_saved_runs_view(sweeps):
    from romexp.tracking.ui_view import RUNS_FILTER, VIEW_TAG

    c = client(sweeps["A"])
    exp = c.get_experiment_by_name("romexp")
    assert exp.tags["mlflow.experimentKind"] == "custom_model_development"
    view = json.loads(exp.tags[VIEW_TAG])
    state = json.loads(view["state"])
    assert view["name"] == "romexp: runs" and state["searchFilter"] == RUNS_FILTER
    # the swept values, then the key metrics, right after the run name and Created (MLflow 3.18)
    assert state["columnOrder"][:6] == [
        "attributes.`Run Name`",
        "runDateAndNestInfo",
        "params.`planner.horizon_h`",
        "params.`seed`",
        "metrics.`d_f_km`",
        "metrics.`twr50`",
    ]
    # the view lists the jobs and the sweep's parent (its summary); sorted by d_f, the parent
    # (no d_f) comes after the jobs
    hits = c.search_runs([exp.experiment_id], filter_string=RUNS_FILTER, order_by=["metrics.d_f_km ASC"])
    assert {r.info.run_name for r in hits} == NAMES_A | {"sweep:h,seed"}
    assert hits[-1].info.run_name == "sweep:h,seed"
    assert (
        f"#/experiments/{exp.experiment_id}/runs?workflowType=machine_learning&viewStateShareKey=romexp-runs"
        in sweeps["stdout"]
    )


@pytest.mark.cli
def test_runs_record_source_user_versions_kernels_environment(sweeps, tmp_path):
    import getpass

    from romexp import kernels

    _, children = split_runs(all_runs(sweeps["A"]))
    run = children[0]
    tags = run.data.tags
    assert tags["mlflow.user"] == getpass.getuser() and tags["mlflow.source.name"] == "romexp"
    if git_commit() != "unknown":
        assert tags["mlflow.source.git.commit"] == git_commit()
    assert tags["romexp.version.numpy"] == np.__version__ and tags["romexp.version.pandas"] == pd.__version__
    assert json.loads(tags["romexp.kernels"]) == kernels.info()
    env = Path(client(sweeps["A"]).download_artifacts(run.info.run_id, "environment.txt", str(tmp_path))).read_text()
    assert f"numpy=={np.__version__}" in env.splitlines() and f"# kernels {tags['romexp.kernels']}" in env
