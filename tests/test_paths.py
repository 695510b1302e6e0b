"""The ``paths`` group (romexp.paths, docs/paths.md): data, cache and output roots that do not depend
on where romexp is installed; the generated data shared by every working directory."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir

from helpers.cli import BIN, FAST, romexp_env
from romexp import paths
from romexp.app import CONF_DIR


@pytest.fixture
def home(tmp_path, monkeypatch):
    h = tmp_path / "home"
    h.mkdir()
    monkeypatch.setenv("HOME", str(h))
    for var in ("XDG_CACHE_HOME", "XDG_DATA_HOME", paths.ENV_CACHE, paths.ENV_DATA, paths.ENV_OUTPUT):
        monkeypatch.delenv(var, raising=False)
    monkeypatch.delenv("ROMEXP_STRATO_DIR", raising=False)
    return h


def _compose(overrides=()):
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        return compose("config", overrides=list(overrides), return_hydra_config=True)


def test_user_directories_follow_xdg(home, monkeypatch, tmp_path):
    assert paths.user_cache_dir() == home / ".cache" / "romexp"
    assert paths.user_data_dir() == home / ".local" / "share" / "romexp"
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xc"))
    monkeypatch.setenv("XDG_DATA_HOME", "relative/ignored")  # the XDG rules: relative values are ignored
    assert paths.user_cache_dir() == tmp_path / "xc" / "romexp"
    assert paths.user_data_dir() == home / ".local" / "share" / "romexp"
    monkeypatch.setenv(paths.ENV_CACHE, "~/my-cache")
    assert paths.cache_dir() == str(home / "my-cache")


def test_the_config_reads_its_roots_from_paths(home, monkeypatch):
    cfg = _compose()
    assert cfg.paths.cache_dir == str(home / ".cache" / "romexp") == cfg.data.cache_dir
    assert cfg.paths.output_dir == "outputs" == cfg.tracking.root
    assert cfg.hydra.run.dir.startswith("outputs/runs/") and cfg.hydra.sweep.dir.startswith("outputs/multirun/")
    strato = _compose(["data=strato"]).data
    assert strato.dir == str(home / ".local" / "share" / "romexp" / "strato")
    cfg = _compose(["data=strato", "paths.data_dir=/data", "paths.output_dir=/scratch/r"])
    assert cfg.data.dir == "/data/strato" and cfg.tracking.root == "/scratch/r"
    assert cfg.hydra.run.dir.startswith("/scratch/r/runs/")
    monkeypatch.setenv("ROMEXP_STRATO_DIR", "/elsewhere/strato")
    monkeypatch.setenv(paths.ENV_CACHE, "/c")
    monkeypatch.setenv(paths.ENV_OUTPUT, "/o")
    cfg = _compose(["data=strato"])
    assert cfg.data.dir == "/elsewhere/strato" and cfg.paths.cache_dir == "/c" and cfg.tracking.root == "/o"


def _run(cwd: Path, home: Path, *args):
    cwd.mkdir(parents=True, exist_ok=True)
    env = romexp_env(home / "unused")  # then without ROMEXP_CACHE_DIR: the user cache directory
    for var in ("ROMEXP_CACHE_DIR", "ROMEXP_STRATO_DIR", "XDG_CACHE_HOME", "XDG_DATA_HOME", "ROMEXP_OUTPUT_DIR"):
        env.pop(var, None)
    env["HOME"] = str(home)
    return subprocess.run([str(BIN / "romexp"), *args], capture_output=True, text=True, timeout=600, cwd=cwd, env=env)


@pytest.mark.cli
def test_generated_data_is_shared_by_every_working_directory(home, tmp_path):
    args = [*FAST, "tracking=none"]
    r1 = _run(tmp_path / "a", home, *args)
    assert r1.returncode == 0, r1.stderr[-2000:]
    (cached,) = (home / ".cache" / "romexp").glob("navier_stokes_*.nc")
    stamp = cached.stat().st_mtime_ns
    r2 = _run(tmp_path / "b", home, *args)
    assert r2.returncode == 0, r2.stderr[-2000:]
    assert list((home / ".cache" / "romexp").glob("navier_stokes_*.nc")) == [cached]
    assert cached.stat().st_mtime_ns == stamp  # read, not generated again
    assert not (tmp_path / "b" / "outputs" / "cache").exists()
    assert list((tmp_path / "b" / "outputs" / "runs").glob("*/*/metrics.json"))  # outputs where it ran


@pytest.mark.cli
def test_a_missing_strato_directory_names_data_dir(home, tmp_path):
    r = _run(tmp_path / "c", home, "data=strato", "tracking=none")
    lines = [ln for ln in r.stderr.strip().splitlines() if " - " not in ln]  # not the log lines
    assert r.returncode == 1 and len(lines) == 2, r.stderr
    want = f"romexp: data.dir: {home / '.local' / 'share' / 'romexp' / 'strato'} (data.dir) is not a directory"
    assert lines[0].startswith(want), lines[0]
    assert "set data.dir=/path/to/strato" in lines[0] and lines[1].startswith("hint: check data.dir")


@pytest.mark.cli
def test_the_compose_api_resolves_the_paths_without_romexp_app(home, tmp_path):
    """A fresh interpreter that composes romexp's configs through Hydra's compose API (no import of
    romexp.app, which registers the resolvers for the commands) still resolves ${romexp.data_dir:}:
    the search path plugin registers them."""
    code = (
        "import sys; from hydra import compose, initialize_config_dir\n"
        f"with initialize_config_dir(config_dir={str(CONF_DIR)!r}, version_base='1.3'):\n"
        "    cfg = compose('config', overrides=['data=strato'])\n"
        "assert 'romexp.app' not in sys.modules\n"
        "print(cfg.paths.data_dir)\n"
    )
    env = romexp_env(tmp_path / "cache", ROMEXP_DATA_DIR=str(tmp_path / "data"))
    r = subprocess.run([str(BIN / "python"), "-c", code], env=env, cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.strip() == str(tmp_path / "data")
