"""romexp as a user installs it: a wheel (not editable) in a fresh virtualenv, run elsewhere.

``make check-install`` (part of ``make test`` and CI) sets ROMEXP_CHECK_INSTALL=1; otherwise
these tests are skipped. The fixture builds the wheel of this checkout (``pip wheel``), makes a
new virtualenv and ``pip install``s the wheel into it with its dependencies from the package
index and pip's cache (``--no-compile``: no bytecode for ~1 GB of dependencies, ~30 s), then
every command runs from an unrelated empty directory with the fresh venv's console scripts.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import pytest

from helpers.cli import FAST, TINY, romexp_env
from helpers.components import PLANNER

REPO = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.skipif(
    os.environ.get("ROMEXP_CHECK_INSTALL") != "1",
    reason="the wheel/fresh-venv check runs in `make check-install` (part of `make test`)",
)


def _pip(*args, timeout=900):
    r = subprocess.run([sys.executable, "-m", "pip", *args], capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
    return r


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("install")
    _pip("wheel", "--no-deps", "--quiet", "-w", str(tmp / "dist"), str(REPO))
    (wheel,) = (tmp / "dist").glob("romexp-*.whl")
    venv = tmp / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=120)
    py = venv / "bin" / "python"
    _pip("--python", str(py), "install", "--quiet", "--no-compile", str(wheel))
    elsewhere = tmp / "elsewhere"  # no romexp/ or conf/ here
    elsewhere.mkdir()
    env = romexp_env(tmp / "cache")
    env.pop("PYTHONPATH", None)
    return {"wheel": wheel, "bin": venv / "bin", "py": py, "cwd": elsewhere, "env": env}


def _run(inst, exe, *args, timeout=300, **extra_env):
    return subprocess.run(
        [str(inst["bin"] / exe), *args],
        capture_output=True,
        text=True,
        cwd=inst["cwd"],
        env={**inst["env"], **extra_env},
        timeout=timeout,
    )


def test_the_wheel_ships_every_config_and_the_venv_imports_it(installed):
    names = set(zipfile.ZipFile(installed["wheel"]).namelist())
    confs = {p.relative_to(REPO).as_posix() for p in (REPO / "romexp" / "conf").rglob("*.yaml")}
    assert len(confs) > 20 and confs <= names
    code = (
        "import importlib.metadata as md, romexp, romexp.app as a;"
        "print(romexp.__file__, a.CONF_DIR, romexp.__version__, md.version('romexp'))"
    )
    r = subprocess.run(
        [str(installed["py"]), "-c", code], capture_output=True, text=True, cwd=installed["cwd"], env=installed["env"]
    )
    mod, conf, version, dist_version = r.stdout.split()
    assert str(installed["bin"].parent) in mod and Path(conf).is_dir()  # the installed copy, not the checkout
    assert str(REPO) not in mod
    assert version == dist_version and version.count(".") >= 1  # one version: the wheel's metadata is __version__


def test_help_of_both_commands(installed):
    r = _run(installed, "romexp", "--help")
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.startswith("romexp: flow-aware path planning")
    planners = ", ".join(sorted(p.stem for p in (REPO / "romexp" / "conf" / "planner").glob("*.yaml")))
    assert f"planner: {planners}" in r.stdout and "twr50" in r.stdout  # every shipped option is listed
    s = _run(installed, "romexp-skill", "--help")
    assert s.returncode == 0, s.stderr[-2000:]
    assert s.stdout.startswith("romexp-skill: forecast skill") and "flow-aware path planning" not in s.stdout


def test_a_tiny_run_from_an_unrelated_directory(installed):
    r = _run(installed, "romexp", *TINY, "tracking.root=store")  # scenario.duration_h=1 is in TINY
    assert r.returncode == 0, r.stderr[-3000:]
    (run_dir,) = (installed["cwd"] / "outputs" / "runs").glob("*/*")
    m = json.loads((run_dir / "metrics.json").read_text())
    assert m["n_steps"] == 6 and m["solver_failures"] == 0
    assert (run_dir / "figures").is_dir() and (installed["cwd"] / "store" / "mlflow.db").is_file()


def test_a_users_component_through_the_searchpath(installed, tmp_path):
    (tmp_path / "my_planners.py").write_text(textwrap.dedent(PLANNER))
    conf = tmp_path / "myconf" / "planner"
    conf.mkdir(parents=True)
    (conf / "climb.yaml").write_text("_target_: my_planners.ClimbPlanner\nhorizon_h: 0.5\nrate_mps: 0.5\n")
    r = _run(
        installed,
        "romexp",
        f"hydra.searchpath=[file://{tmp_path / 'myconf'}]",
        "planner=climb",
        *FAST,
        "tracking=none",
        f"hydra.run.dir={tmp_path}/run",
        PYTHONPATH=str(tmp_path),
    )
    assert r.returncode == 0, r.stderr[-2000:]
    assert json.loads((tmp_path / "run" / "metrics.json").read_text())["u_rms_mps"] == pytest.approx(0.5, abs=1e-12)


def test_a_preset_in_the_working_directorys_conf(installed, tmp_path):
    conf = installed["cwd"] / "conf" / "experiment"  # the unrelated directory's own conf/
    conf.mkdir(parents=True)
    (conf / "mine.yaml").write_text("# @package _global_\ndefaults:\n  - override /planner: hold\nseed: 5\n")
    try:
        r = _run(installed, "romexp", "experiment=mine", *FAST, "tracking=none", f"hydra.run.dir={tmp_path}/run")
    finally:
        (conf / "mine.yaml").unlink()  # the other tests run from the same directory
    assert r.returncode == 0, r.stderr[-2000:]
    saved = (tmp_path / "run" / "config.yaml").read_text()
    assert "HoldPlanner" in saved and "seed: 5" in saved
