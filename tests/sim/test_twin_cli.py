"""``romexp experiment=twin`` end to end on a tiny twin (console scripts)."""

from __future__ import annotations

import json

from helpers.cli import run_romexp, tiny_cache  # noqa: F401

TWIN_TINY = [
    "experiment=twin",
    "data.nx=8",
    "data.ny=8",
    "data.nz=8",
    "data.spinup_h=12",
    "data.train_days=1",
    "data.test_hours=4",
    "data.gap_h=1",
    "data.progress=false",
    "data.forecast_every_h=6",
    "flow_model.error_model.n_modes=3",
    "scenario.duration_h=1",
    "planner.horizon_h=0.5",
]


def test_twin_closed_loop_end_to_end(tmp_path, tiny_cache):
    r = run_romexp(
        [*TWIN_TINY, "figures=true", "skill.max_lead_h=3", "tracking=none"], tmp_path, tiny_cache, tracked=False
    )
    assert r.returncode == 0, r.stderr[-3000:]
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert m["n_steps"] == 6 and m["n_modes"] == 3 and m["solver_failures"] == 0
    assert 0 < m["field_rmse_mps"] < 5 and -1 <= m["gamma_bar"] <= 1
    for lead in ("1h", "3h"):  # the anchored skill: model, persistence of the error, forecast alone
        assert {f"forecast_rmse_{lead}", f"persistence_rmse_{lead}", f"forecast_only_rmse_{lead}"} <= set(m)
    assert (tmp_path / "run" / "figures").is_dir()
