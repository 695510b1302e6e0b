"""A user's own component: a class in their module plus a yaml in their config directory."""

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from helpers.cli import TINY
from helpers.components import PLANNER


@pytest.mark.cli
def test_user_planner_runs_through_searchpath(tmp_path):
    (tmp_path / "my_planners.py").write_text(textwrap.dedent(PLANNER))
    conf = tmp_path / "myconf" / "planner"
    conf.mkdir(parents=True)
    (conf / "climb.yaml").write_text("_target_: my_planners.ClimbPlanner\nhorizon_h: 0.5\nrate_mps: 0.5\n")
    env = dict(os.environ, PYTHONPATH=str(tmp_path), ROMEXP_CACHE_DIR=str(tmp_path / "cache"))
    exe = Path(sys.executable).parent / "romexp"
    r = subprocess.run(
        [
            str(exe),
            f"hydra.searchpath=[file://{tmp_path / 'myconf'}]",
            "planner=climb",
            *TINY,
            "figures=false",
            "skill.enabled=false",
            "tracking=none",
            f"hydra.run.dir={tmp_path}/run",
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=env,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert abs(m["u_rms_mps"] - 0.5) < 1e-12  # the user's planner drove the loop
