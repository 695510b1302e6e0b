"""Benchmark matrices: the strato_matrix preset is navigation.py's MATRIX, `romexp-report --paired`
prints navigation.py's tables to the digit from the tracking store, and a resumed sweep skips the
jobs that finished."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from helpers.cli import store_template, tiny_cache  # noqa: F401  (fixtures)
from romexp.app import CONF_DIR
from romexp.tracking import paired
from romexp.tracking.summary import is_series

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import navigation

METRICS = ("twr50", "mean_dist_km", "climb_h", "sink_h", "field_rmse_mps", "path_wind_rmse_mps", "d_f_km")


def _compose(overrides, hydra=False):
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        return compose("config", overrides=overrides, return_hydra_config=hydra)


@pytest.mark.slow
def test_strato_matrix_preset_is_navigations_matrix():
    cfg = _compose(["+benchmark=strato_matrix"], hydra=True)
    params = cfg.hydra.sweeper.params
    assert str(params["strato_config"]).split(",") == list(navigation.MATRIX)
    assert str(params["data.test_episode"]) == "range(10,20)" and navigation.TEST_EPISODES == list(range(10, 20))
    for name, overrides in navigation.MATRIX.items():
        ours = _compose(["+benchmark=strato_matrix", f"strato_config={name}", "data.test_episode=13"])
        # as navigation.py runs it: a configuration's own presets join the strato preset's list
        presets = ["strato_48h"] + [o.split("=", 1)[1] for o in overrides if o.startswith("experiment=")]
        rest = [o for o in overrides if not o.startswith("experiment=")]
        theirs = _compose([f"experiment=[{','.join(presets)}]", "data.test_episode=13", "seed=13", *rest])
        a = OmegaConf.to_container(ours, resolve=True)
        b = OmegaConf.to_container(theirs, resolve=True)
        assert a.pop("benchmark") == {"config": name}
        assert a.pop("resume") is True and a["tracking"].pop("experiment") == "strato_matrix"
        b["tracking"].pop("experiment")
        b.pop("resume")
        assert a == b, name


def _fake_metrics(rng, cfg_i, ep):
    return {m: float(rng.normal(1 + 0.1 * cfg_i, 0.3) + 0.01 * ep) for m in METRICS} | {"n_steps": 282}


@pytest.mark.slow
def test_report_paired_prints_navigations_tables_to_the_digit(tmp_path, capsys):
    from mlflow.entities import Metric, Param
    from mlflow.tracking import MlflowClient

    from romexp.report import main as report

    rng = np.random.default_rng(4)
    configs = ["sqp_forecast", "sqp_ekf", "fdp_ekf"]
    episodes = [10, 11, 12, 13, 15]  # fdp_ekf lacks episode 14 below: pairs over the common ones
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    client = MlflowClient(tracking_uri=uri)
    exp = client.create_experiment("strato_matrix")
    parent = client.create_run(exp, run_name="sweep", tags={"romexp.kind": "sweep"}).info.run_id
    dirs: dict[str, list[Path]] = {c: [] for c in configs}
    for i, c in enumerate(configs):
        for ep in [*episodes, 14] if c != "fdp_ekf" else episodes:
            for start in (0, 1) if ep == 11 else (0,):  # two starts of episode 11: averaged first
                m = _fake_metrics(rng, i, ep)
                d = tmp_path / "runs" / c / (f"ep{ep:02d}" + (f"s{start}" if start else ""))
                d.mkdir(parents=True)
                (d / "metrics.json").write_text(json.dumps(m))
                dirs[c].append(d)
                run = client.create_run(exp, tags={"mlflow.parentRunId": parent, "romexp.kind": "job"}).info.run_id
                client.log_batch(
                    run,
                    metrics=[Metric(k, v, 0, 0) for k, v in m.items()],
                    params=[Param("benchmark.config", c), Param("data.test_episode", str(ep))],
                )
                client.set_terminated(run, "FINISHED")
    client.set_terminated(parent, "FINISHED")

    rows, eps = navigation.per_episode(dirs)
    pairs = [("sqp_ekf", "sqp_forecast"), ("fdp_ekf", "sqp_ekf")]
    expected = [
        navigation.table(rows, navigation.SUMMARY),
        navigation.table(rows, navigation.ESTIMATION),
        navigation.paired_table(rows, eps, pairs),
    ]
    out_csv = tmp_path / "paired.csv"
    argv = ["--uri", uri, "--by", "benchmark.config", "--out", str(out_csv)]
    argv += ["--paired", "sqp_ekf,sqp_forecast", "--paired", "fdp_ekf,sqp_ekf", "--groups", ",".join(configs)]
    assert report(argv) == 0
    text = capsys.readouterr().out
    for block in expected:
        assert block in text
    assert "| fdp_ekf - sqp_ekf | 5 |" in text  # episode 14 only in one of them
    assert "| sqp_ekf - sqp_forecast | 6 |" in text
    # the default order of the groups is that of their first runs (the sweep's order)
    capsys.readouterr()
    assert report(argv[:-2]) == 0
    assert navigation.table(rows, navigation.SUMMARY) in capsys.readouterr().out
    with pytest.raises(SystemExit, match="no finished runs of \\['nope'\\]"):
        report([*argv[:4], "--paired", "nope,sqp_ekf"])


def test_mean_sem_and_paired_differences_by_hand():
    rows = {"a": [{"twr50": 1.0}, {"twr50": 0.5}, {"twr50": 0.0}], "b": [{"twr50": 0.25}, {"twr50": 0.5}]}
    units = {"a": [1, 2, 3], "b": [2, 3]}
    t = paired.paired_table(rows, units, [("a", "b")], keys=[("twr50", "TWR50", 3)])
    # differences on units 2, 3: 0.25, -0.5 -> mean -0.125, sem std(ddof=1)/sqrt(2) = 0.375
    assert t.splitlines()[-1] == "| a - b | 2 | -0.125 ± 0.375 |"
    assert paired.table(rows, [("twr50", "TWR50", 2)]).splitlines()[2] == "| a | 3 | 0.50 ± 0.29 |"


# -- resume: a sweep's job whose config already FINISHED is skipped -------------------------


@pytest.mark.slow
def test_resumed_sweep_skips_finished_jobs_and_reruns_killed_ones(tmp_path, tiny_cache, store_template):
    from helpers.cli import FAST, all_runs, client, run_romexp, seed_store, split_runs

    root = seed_store(tmp_path / "root", store_template)
    r = run_romexp(["-m", *FAST, "resume=true", "seed=0,1"], root, tiny_cache, timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]
    first = {x.data.params["seed"]: x for x in split_runs(all_runs(root))[1]}
    client(root).set_terminated(first["1"].info.run_id, "KILLED")  # as if interrupted
    r = run_romexp(["-m", *FAST, "resume=true", "seed=0,1,2"], root, tiny_cache, timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.count("[romexp] skipped") == 1
    parents, children = split_runs(all_runs(root))
    latest = max(parents, key=lambda p: p.info.start_time).info.run_id
    second = {x.data.params["seed"]: x for x in children if x.data.tags.get("mlflow.parentRunId") == latest}
    assert sorted(second) == ["0", "1", "2"] and all(x.info.status == "FINISHED" for x in second.values())
    assert second["0"].data.tags["romexp.resumed_from"] == first["0"].info.run_id
    assert "romexp.resumed_from" not in second["1"].data.tags  # the KILLED one ran again
    assert "romexp.resumed_from" not in second["2"].data.tags
    m0, m0_again = first["0"].data.metrics, second["0"].data.metrics
    assert {k: v for k, v in m0.items() if not is_series(k)} == m0_again
    assert second["0"].data.tags["romexp.config_hash"] == first["0"].data.tags["romexp.config_hash"]
    assert second["1"].data.tags["romexp.config_hash"] != second["0"].data.tags["romexp.config_hash"]
