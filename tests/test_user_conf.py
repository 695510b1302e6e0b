"""The user's config directories (``conf/`` of the working directory, ``$ROMEXP_CONF_DIR``) on the
search path of romexp's Hydra applications, after the package's own configs (docs/configuration.md)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.errors import MissingConfigException

from helpers.cli import FAST, run_romexp
from romexp.cli import check_overrides
from romexp.errors import ConfigError, RomexpError
from romexp.paths import CONF_DIR, ENV_CONF, is_romexp_search_path, user_conf_dirs

PRESET = """\
# @package _global_
defaults:
  - override /planner: hold
seed: 7
planner:
  horizon_h: 2.0
"""
COMPONENT = "defaults:\n  - dp_forward\n  - _self_\nhorizon_h: 3.0\n"


def _compose(overrides=()):
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose("config", overrides=list(overrides))


@pytest.fixture
def project(tmp_path, monkeypatch):
    """A working directory with conf/experiment/foo.yaml and conf/planner/bar.yaml."""
    monkeypatch.delenv(ENV_CONF, raising=False)
    (tmp_path / "conf" / "experiment").mkdir(parents=True)
    (tmp_path / "conf" / "planner").mkdir()
    (tmp_path / "conf" / "experiment" / "foo.yaml").write_text(PRESET)
    (tmp_path / "conf" / "planner" / "bar.yaml").write_text(COMPONENT)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_a_preset_and_a_component_in_the_working_directorys_conf_are_options(project):
    assert user_conf_dirs() == [project / "conf"]
    cfg = _compose(["experiment=foo"])
    assert cfg.seed == 7 and cfg.planner.horizon_h == 2.0
    assert cfg.planner._target_ == "romexp.planners.baselines.HoldPlanner"  # the preset's override /planner
    cfg = _compose(["planner=bar"])  # a component extending a shipped option of its group
    assert cfg.planner._target_ == "romexp.planners.dp_forward.ForwardDPPlanner" and cfg.planner.horizon_h == 3.0


def test_the_package_defaults_resolve_without_a_user_directory(tmp_path, monkeypatch):
    monkeypatch.delenv(ENV_CONF, raising=False)
    monkeypatch.chdir(tmp_path)  # no conf/ here
    assert user_conf_dirs() == []
    cfg = _compose()
    assert cfg.planner._target_ == "romexp.planners.sqp.SQPPlanner" and cfg.seed == 0
    assert _compose(["experiment=strato_48h"]).data._target_ == "romexp.data.strato.StratoSource"
    with pytest.raises(MissingConfigException):
        _compose(["experiment=foo"])


def test_romexp_conf_dir_adds_directories_before_the_working_directorys(project, tmp_path_factory, monkeypatch):
    other = tmp_path_factory.mktemp("mine")
    (other / "planner").mkdir()
    (other / "planner" / "mine.yaml").write_text("defaults:\n  - greedy\n")
    monkeypatch.setenv(ENV_CONF, os.pathsep.join([str(other), str(project / "conf")]))  # the cwd's conf listed once
    assert user_conf_dirs() == [other, project / "conf"]
    assert _compose(["planner=mine"]).planner._target_ == "romexp.planners.baselines.GreedyPlanner"
    assert _compose(["experiment=foo"]).seed == 7


def test_a_romexp_conf_dir_that_is_no_directory_is_one_line_naming_the_variable(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv(ENV_CONF, str(tmp_path / "nope"))
    with pytest.raises(ConfigError, match=rf"^{ENV_CONF}: .*nope is not a directory; create it"):
        user_conf_dirs()


def test_a_user_file_with_a_shipped_options_name_is_an_error_not_silently_ignored(project):
    (project / "conf" / "planner" / "sqp.yaml").write_text("horizon_h: 1.0\n")
    with pytest.raises(RomexpError, match=r"planner/sqp.yaml: planner=sqp is an option romexp ships.*rename it"):
        user_conf_dirs()
    (project / "conf" / "planner" / "sqp.yaml").unlink()
    (project / "conf" / "config.yaml").write_text("seed: 3\n")  # a top-level file is no option: ignored
    assert user_conf_dirs() == [project / "conf"] and _compose().seed == 0


def test_the_override_check_knows_the_user_options(project):
    check_overrides(["planner=bar", "experiment=foo"], CONF_DIR)  # no SystemExit
    with pytest.raises(SystemExit, match=r"did you mean planner=bar\?"):
        check_overrides(["planner=barr"], CONF_DIR)


def test_other_hydra_apps_do_not_get_the_users_conf(project, tmp_path_factory):
    app = tmp_path_factory.mktemp("otherapp")
    (app / "config.yaml").write_text("defaults:\n  - planner: bar\n")
    with initialize_config_dir(config_dir=str(app), version_base="1.3"), pytest.raises(MissingConfigException):
        compose("config")
    assert is_romexp_search_path([str(CONF_DIR)]) and is_romexp_search_path(["pkg://romexp.conf"])
    assert not is_romexp_search_path(["pkg://hydra.conf", f"file://{app}"])


@pytest.mark.cli
def test_the_cli_picks_a_preset_from_the_working_directorys_conf(tmp_path, monkeypatch):
    monkeypatch.delenv(ENV_CONF, raising=False)
    root = tmp_path / "project"
    (root / "conf" / "experiment").mkdir(parents=True)
    (root / "conf" / "experiment" / "foo.yaml").write_text(PRESET)
    r = run_romexp(["experiment=foo", *FAST, "tracking=none"], root, tmp_path / "cache", tracked=False)
    assert r.returncode == 0, r.stderr[-2000:]
    run = Path(root / "run")
    assert json.loads((run / "metrics.json").read_text())["u_rms_mps"] == 0.0  # the preset's hold planner flew
    saved = (run / "config.yaml").read_text()
    assert "HoldPlanner" in saved and "seed: 7" in saved
