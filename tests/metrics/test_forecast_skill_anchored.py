"""Forecast skill of a model anchored on a forecast: vs the forecast alone and persistence of the error."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from romexp.data.contract import error_dataset
from romexp.metrics.forecast_skill import forecast_skill, skill_metrics
from romexp.rom.anchored import ForecastAnchored
from romexp.rom.ar1 import DampedPersistence
from romexp.sim.backends import horizontal_rmse
from romexp.sim.truth import TrueWind

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "sim"))
from helpers.forecast_case import forecast_dataset


def test_anchored_skill_columns(grid):
    train = forecast_dataset(grid, n=30, every=6, seed=1)
    test = forecast_dataset(grid, n=12, every=6, seed=2, noise=0.1)
    model = ForecastAnchored(DampedPersistence(n_modes=3)).fit(train)
    df = forecast_skill(model, test, max_lead_h=3.0, n_starts=4, dt_s=1800.0)
    assert list(df.columns) == ["lead_h", "model_rmse_mps", "persistence_rmse_mps", "forecast_rmse_mps", "n_starts"]
    # starts inside each forecast (issues at 0 h and 6 h, 3 h of lead room): 0..2 h and 6..8 h
    err = TrueWind(error_dataset(test), ("u", "v"))
    starts = np.concatenate([np.linspace(0, 2, 4), np.linspace(6, 8, 4)])[[0, 2, 5, 7]] * 3600.0
    b = model.basis_
    for j, lead in enumerate(df.lead_h * 3600.0):
        fc = np.mean([horizontal_rmse(b, np.zeros(b.n_modes), err.field(s + lead) + b.mean) for s in starts])
        per = np.mean([horizontal_rmse(b, b.project(err.field(s)), err.field(s + lead)) for s in starts])
        mod = np.mean(
            [
                horizontal_rmse(
                    b, model.forecast(b.project(err.field(s)), 1800.0, 6)[int(lead // 1800)], err.field(s + lead)
                )
                for s in starts
            ]
        )
        assert df.forecast_rmse_mps[j] == pytest.approx(fc, rel=1e-10)
        assert df.persistence_rmse_mps[j] == pytest.approx(per, rel=1e-10)
        assert df.model_rmse_mps[j] == pytest.approx(mod, rel=1e-10)
    assert df.model_rmse_mps[0] < df.forecast_rmse_mps[0]
    m = skill_metrics(df)
    assert m["forecast_only_rmse_2h"] == df.forecast_rmse_mps[2]
    alone = forecast_skill(ForecastAnchored(None).fit(train), test, max_lead_h=3.0, n_starts=4, dt_s=1800.0)
    np.testing.assert_allclose(alone.model_rmse_mps, df.forecast_rmse_mps, rtol=1e-12)
