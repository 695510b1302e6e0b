import json
import os
import subprocess
import sys
from pathlib import Path

import pandas as pd

from helpers.cli import TINY


def test_romexp_skill_scores_a_model_without_a_closed_loop(tmp_path):
    env = dict(os.environ, ROMEXP_CACHE_DIR=str(tmp_path / "cache"))
    exe = Path(sys.executable).parent / "romexp-skill"
    overrides = [o for o in TINY if not o.startswith(("scenario.", "planner."))]
    r = subprocess.run(
        [str(exe), *overrides, "skill.max_lead_h=2", "tracking=none", f"hydra.run.dir={tmp_path}/run"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=env,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    df = pd.read_csv(tmp_path / "run" / "forecast_skill.csv")
    assert list(df.lead_h) == [0.0, 1.0, 2.0]
    assert df.model_rmse_mps.iloc[0] == df.persistence_rmse_mps.iloc[0]  # both start from the projected truth
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert m["forecast_rmse_2h"] == df.model_rmse_mps.iloc[2]
    assert (tmp_path / "run" / "fig_forecast_skill.png").stat().st_size > 1000
    assert "closed loop" not in r.stdout
