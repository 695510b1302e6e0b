"""The Hydra application: every option composes, bad config fails fast, a tiny run end to end."""

import itertools
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir

from helpers.cli import TINY
from romexp.app import CONF_DIR
from romexp.experiment import GROUPS, ConfigError, build

CONF = Path(CONF_DIR)
EXTRA = {("data", "era5"): ["data.paths=[/nonexistent/file.nc]"]}


def options(group):
    return sorted(p.stem for p in (CONF / group).glob("*.yaml"))


def compose_cfg(overrides):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose("config", overrides=overrides, return_hydra_config=False)


@pytest.mark.parametrize("group,option", [(g, o) for g in GROUPS for o in options(g)])
def test_every_option_composes_and_builds(group, option):
    cfg = compose_cfg([f"{group}={option}", *EXTRA.get((group, option), [])])
    parts = build(cfg)
    assert set(parts) == set(GROUPS)
    from hydra.utils import get_class

    from romexp.interfaces import Estimator, Planner

    for g, part in parts.items():
        assert type(part) is get_class(cfg[g]["_target_"]), (g, type(part))
        # the yaml's scalar values reach the component (stored under their own names)
        for key, val in cfg[g].items():
            if isinstance(val, (bool, int, float, str)) and not key.startswith("_") and hasattr(part, key):
                got = getattr(part, key)
                if isinstance(got, (bool, int, float, str)):
                    assert got == pytest.approx(val) if isinstance(val, float) else got == val, (g, key, got, val)
    assert isinstance(parts["estimator"], Estimator) and isinstance(parts["planner"], Planner)
    assert callable(parts["flow_model"].fit) and callable(parts["data"].load)


def test_every_model_estimator_planner_combination_builds():
    """Every flow model x estimator x planner builds. Each option is composed once and the
    combinations are made by swapping the three groups' nodes into the base config: valid because
    an option of these groups changes nothing outside its own group (checked here), and 300
    compositions would cost minutes."""
    from omegaconf import OmegaConf

    groups = ("flow_model", "estimator", "planner")
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        base = compose("config", overrides=[], return_hydra_config=False)
        nodes = {g: {o: compose("config", overrides=[f"{g}={o}"]) for o in options(g)} for g in groups}
    plain = OmegaConf.to_container(base)
    assert isinstance(plain, dict)
    for g, by_option in nodes.items():
        for o, cfg in by_option.items():
            mine = OmegaConf.to_container(cfg)
            assert isinstance(mine, dict)
            rest = [k for k in plain.keys() | mine.keys() if k != g and plain.get(k) != mine.get(k)]
            assert rest == [], f"{g}={o} also changes {rest}: combine it by composition instead"
    combos = list(itertools.product(*(nodes[g] for g in groups)))
    assert len(combos) >= 5 * 4 * 2
    for combo in combos:
        cfg = base.copy()
        for g, o in zip(groups, combo):
            cfg[g] = nodes[g][o][g]
        build(cfg)


def test_experiment_presets_compose():
    for preset in options("experiment"):
        data = compose_cfg([f"experiment={preset}"]).data
        # keys(), not `in data`: a DictConfig says a "???" (mandatory, unset) key is not in it
        paths = ["data.paths=[/x.nc]"] if "paths" in data.keys() else []  # noqa: SIM118
        build(compose_cfg([f"experiment={preset}", *paths]))  # ERA5 presets need files


@pytest.mark.parametrize(
    "override,match",
    [
        ("planner.horizon_h=-1", "horizon_h"),
        ("planner.horizon_h=0.25", "horizon_h"),
        ("scenario.u_max_mps=0", "u_max_mps"),
        ("scenario.dt_min=0", "dt_min"),
        ("planner.horizon_h=abc", r"planner.horizon_h='abc': expected a number"),
        ("+planner.horizon=6", r"planner.horizon: not a parameter of SQPPlanner; valid keys: horizon_h"),
        ("flow_model.n_modes=2.5", r"flow_model.n_modes=2.5"),
    ],
)
def test_bad_values_fail_before_work(override, match):
    with pytest.raises((ConfigError, ValueError), match=match):
        build(compose_cfg([override]))


def _run_cli(args, tmp_path, timeout=600, **extra_env):
    env = dict(os.environ, ROMEXP_CACHE_DIR=str(tmp_path / "cache"), MPLBACKEND="Agg", **extra_env)
    env.pop("MLFLOW_TRACKING_URI", None)
    exe = Path(sys.executable).parent / "romexp"
    return subprocess.run(
        [
            str(exe),
            *args,
            f"tracking.root={tmp_path}",
            f"hydra.run.dir={tmp_path}/run",
            f"hydra.sweep.dir={tmp_path}/multi",
        ],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=tmp_path,
        env=env,
    )


@pytest.mark.cli
def test_unknown_option_lists_valid_ones(tmp_path):
    r = _run_cli(["planner=nope"], tmp_path, timeout=120)
    assert r.returncode != 0
    assert "nope" in r.stderr and "sqp" in r.stderr


@pytest.mark.cli
def test_tiny_end_to_end_run_writes_metrics_and_mlflow(tmp_path):
    r = _run_cli(TINY + ["seed=3"], tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    for key in (
        "d_f_km",
        "gamma_bar",
        "u_rms_mps",
        "runtime_s",
        "twr50",
        "mean_dist_km",
        "solve_p50_ms",
        "solve_p95_ms",
        "solver_failures",
        "field_rmse_mps",
    ):
        assert key in metrics
    assert metrics["n_steps"] == 6
    assert "twr50" in r.stdout  # the table is printed
    import xarray as xr

    with xr.open_dataset(tmp_path / "run" / "trajectory.nc") as tr:  # CF: decoded times (romexp.sim.trajectory)
        assert tr["time"].size == 7 and str(tr["time"].values[0]) == "2000-01-01T00:00:00.000000000"
        assert tr.attrs["featureType"] == "trajectory" and tr.attrs["radius_m"] == 50e3
    from mlflow.tracking import MlflowClient

    c = MlflowClient(tracking_uri=f"sqlite:///{tmp_path / 'mlflow.db'}")
    runs = c.search_runs([c.get_experiment_by_name("romexp").experiment_id])
    assert len(runs) == 1 and runs[0].info.status == "FINISHED"
    assert runs[0].data.metrics["d_f_km"] == pytest.approx(metrics["d_f_km"])
    assert runs[0].data.params["seed"] == "3"
    assert len(c.get_metric_history(runs[0].info.run_id, "series/distance_km")) == 6


@pytest.mark.parametrize(
    "args,first,hint",
    [
        (
            ["planer=rti"],
            "romexp: planer=rti: 'planer' is neither a config group nor a key; did you mean planner=rti?",
            "hint: groups: benchmark, data, estimator, experiment, flow_model, paths, planner, scenario, "
            "strato_config, tracking",
        ),
        (
            ["planner=sqpp"],
            "romexp: planner=sqpp: no option 'sqpp' in group planner; did you mean planner=sqp?",
            "hint: the options of planner: " + ", ".join(options("planner")),
        ),
        (
            ["-m", "planner=sqp,rtii"],
            "romexp: planner=sqp,rtii: no option 'rtii' in group planner; did you mean planner=rti?",
            "hint: the options of planner",
        ),
        (
            ["planner.horizn_h=6"],
            "romexp: planner.horizn_h=6: planner (sqp) has no key 'horizn_h'; did you mean planner.horizon_h?",
            "hint: the keys of planner: ",
        ),
        (
            ["planner.horizon_h=abc"],
            "romexp: planner.horizon_h='abc': expected a number (got str)",
            "hint: romexp --help",
        ),
        (["data=era5", "data.paths=[/nonexistent/file.nc]"], "romexp: ", "hint: check data.paths"),
    ],
)
@pytest.mark.cli
def test_user_errors_print_one_line_and_a_hint(tmp_path, args, first, hint):
    r = _run_cli(args, tmp_path, timeout=120)
    lines = [ln for ln in r.stderr.strip().splitlines() if "INFO mlflow" not in ln]  # store creation log
    assert r.returncode == 1 and len(lines) == 2, r.stderr
    assert lines[0].startswith(first) and lines[1].startswith(hint)
    assert "+planer" not in r.stderr and "Traceback" not in r.stderr and "HYDRA_FULL_ERROR=1 for" not in r.stderr


@pytest.mark.cli
def test_full_traceback_only_with_hydra_full_error(tmp_path):
    r = _run_cli(["planner.horizon_h=abc"], tmp_path, timeout=120)
    assert "Traceback" not in r.stderr
    r = _run_cli(["planner.horizon_h=abc"], tmp_path, timeout=120, HYDRA_FULL_ERROR="1")
    assert r.returncode == 1 and "Traceback (most recent call last)" in r.stderr
    assert "ConfigTypeError: planner.horizon_h='abc': expected a number" in r.stderr


@pytest.mark.cli
def test_sweep_failing_before_its_first_job_ends_its_parent_failed(tmp_path):
    # a preset switches the key check off: Hydra finds the typo while composing the first job
    # (runs of a preset go to the experiment named after it)
    r = _run_cli(["-m", "experiment=paper_table", "planner.horizn_h=0.5,1", *TINY], tmp_path, timeout=120)
    assert r.returncode != 0
    from mlflow.tracking import MlflowClient

    c = MlflowClient(tracking_uri=f"sqlite:///{tmp_path / 'mlflow.db'}")
    runs = c.search_runs([c.get_experiment_by_name("paper_table").experiment_id])
    parents = [x for x in runs if x.data.tags.get("romexp.kind") == "sweep"]
    assert len(parents) == 1 and parents[0].info.status == "FAILED", [(x.info.run_name, x.info.status) for x in runs]


def test_override_check_reads_the_searchpath_and_stands_aside_when_it_cannot(tmp_path):
    from romexp.cli import check_overrides

    (tmp_path / "planner").mkdir()
    (tmp_path / "planner" / "climb.yaml").write_text("_target_: my.Climb\nrate_mps: 0.5\n")
    sp = f"hydra.searchpath=[file://{tmp_path}]"
    check_overrides([sp, "planner=climb", "planner.rate_mps=1"], CONF_DIR)
    with pytest.raises(SystemExit, match=r"no option 'climbb' in group planner; did you mean planner=climb\?"):
        check_overrides([sp, "planner=climbb"], CONF_DIR)
    with pytest.raises(SystemExit, match=r"planner \(climb\) has no key 'rate'; did you mean planner.rate_mps\?"):
        check_overrides([sp, "planner=climb", "planner.rate=1"], CONF_DIR)
    check_overrides(["hydra.searchpath=[pkg://no.such.module]", "planner=anything"], CONF_DIR)  # Hydra decides
    check_overrides(
        [
            "seed=1",
            "+newkey=1",
            "~figures",
            "hydra/launcher=joblib",
            "planner=sqp,rti",
            "experiment=paper_table",
            "planner.horizon_h=6",
            "-m",
        ],
        CONF_DIR,
    )
