import numpy as np
import pytest

from helpers.models import dataset_from_basis, rotating_rom
from romexp.metrics.forecast_skill import forecast_skill, skill_metrics


def test_perfect_model_has_no_error_and_persistence_grows(basis):
    model = rotating_rom(basis, period_h=8.0)
    a = model.forecast(np.sqrt(basis.energies) * 2, 3600.0, 24)
    ds = dataset_from_basis(basis, a)  # the truth is this model's own trajectory, on the basis
    df = forecast_skill(model, ds, max_lead_h=12, n_starts=7, dt_s=600.0)
    assert df.n_starts.iloc[0] == 7
    assert df.model_rmse_mps.max() < 1e-3 * df.persistence_rmse_mps.max()
    assert df.persistence_rmse_mps.iloc[0] == pytest.approx(0.0, abs=1e-9)
    assert df.persistence_rmse_mps.iloc[3] > df.persistence_rmse_mps.iloc[1] > 0
    m = skill_metrics(df)
    assert m["forecast_rmse_6h"] == pytest.approx(df.model_rmse_mps.iloc[6])


def test_truncation_error_is_included(basis):
    model = rotating_rom(basis)
    a = model.forecast(np.sqrt(basis.energies), 3600.0, 14)
    ds = dataset_from_basis(basis, a)
    ds["u"] = ds["u"] + 0.7  # a uniform wind the basis (zero-mean modes, fixed mean) cannot represent
    df = forecast_skill(model, ds, max_lead_h=12, n_starts=2, dt_s=600.0)
    # RMS over (u, v) of a 0.7 m/s error on u alone, at every lead (projection of a constant
    # onto these modes is not zero, so allow a small part of it to be absorbed)
    assert df.model_rmse_mps.iloc[0] == pytest.approx(0.7 / np.sqrt(2), rel=0.15)


def test_span_too_short_is_a_clear_error(basis):
    model = rotating_rom(basis)
    ds = dataset_from_basis(basis, np.zeros((5, basis.n_modes)))
    with pytest.raises(ValueError, match="max_lead_h"):
        forecast_skill(model, ds, max_lead_h=12)
