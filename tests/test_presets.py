"""Presets by name (romexp.presets): ``experiment=NAME`` with an ``experiment: null`` default,
``+experiment=NAME`` still accepted by the console scripts, hints that work when pasted."""

from __future__ import annotations

import subprocess

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from helpers.cli import BIN, romexp_env
from romexp.app import CONF_DIR
from romexp.presets import normalize_argv, preset_choice
from romexp.tracking.mlflow_tracker import preset_experiment


def test_config_has_a_null_preset_after_self():
    defaults = OmegaConf.load(f"{CONF_DIR}/config.yaml").defaults
    items = [d if isinstance(d, str) else next(iter(d)) for d in defaults]
    assert items[-1] == "experiment" and items.index("_self_") < items.index("experiment")
    assert defaults[-1]["experiment"] is None


def test_normalize_and_choice():
    assert normalize_argv(["+experiment=twin", "++experiment=a", "seed=1", "+x=1", "experiment=b"]) == [
        "experiment=twin",
        "experiment=a",
        "seed=1",
        "+x=1",
        "experiment=b",
    ]
    assert preset_choice({"experiment": "twin"}) == "twin"
    assert preset_choice({"experiment": None}, ["seed=1", "+experiment=[paper_era5,paper_table]"]) == (
        "[paper_era5,paper_table]"
    )
    assert preset_experiment(preset_choice({}, ["experiment=[paper_era5,paper_table]"])) == "paper_era5+paper_table"
    assert preset_choice({"experiment": None}, ["seed=1"]) is None


def test_preset_by_name_wins_over_the_primary_config():
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        cfg = compose("config", overrides=["experiment=strato_48h"])
        base = compose("config")
    assert cfg.data._target_.endswith("StratoSource") and not base.data._target_.endswith("StratoSource")
    assert cfg.scenario.start_alt_km == 17.0 and base.scenario.start_alt_km == 22.0


def _romexp(tmp_path, *args):
    return subprocess.run(
        [str(BIN / "romexp"), *args],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
        env=romexp_env(tmp_path / "cache"),
    )


@pytest.mark.parametrize("typo", ["+experiment=strato48h", "experiment=strato48h"])
@pytest.mark.cli
def test_typo_hint_can_be_pasted(tmp_path, typo):
    r = _romexp(tmp_path, typo)
    assert r.returncode == 1
    first = r.stderr.strip().splitlines()[0]
    assert first.endswith("did you mean experiment=strato_48h?"), r.stderr
    suggestion = first.rsplit("did you mean ", 1)[1].rstrip("?")
    for spelling in (suggestion, "+experiment=strato_48h"):  # pasted, and the older spelling
        ok = _romexp(tmp_path, spelling, "--cfg", "job")
        assert ok.returncode == 0, ok.stderr
        assert "romexp.data.strato.StratoSource" in ok.stdout and "start_alt_km: 17.0" in ok.stdout


@pytest.mark.parametrize("preset", ["ble", "ble_sqp"])
def test_a_navigator_preset_is_refused_by_the_closed_loop_before_any_work(tmp_path, preset):
    from romexp.experiment import ConfigError, run_experiment

    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        cfg = compose("config", overrides=[f"experiment={preset}"])
    with pytest.raises(ConfigError, match=r"^navigator: .*romexp-ble"):
        run_experiment(cfg, tmp_path / "run")
    assert not (tmp_path / "run").exists()
