"""Forecast skill: RMSE of the forecast wind field against the truth as a function of lead time.

From each start time s on the test span, the model forecasts from the true field's projection
a(s) = <v_true(s) - ubar, phi>, stepping at ``dt_s``; at each lead L the error is the
volume-weighted RMS of the horizontal wind difference between ubar + Phi a_hat(s + L) and the
full true field v_true(s + L) (so the basis truncation error is included). Persistence (a(s)
frozen) is scored beside it. Start times are spread evenly over the part of the span that
leaves room for the longest lead.

Anchored models (``model.anchored``, ``romexp.rom.anchored``) on a test span with a forecast f
are scored on the forecast ERROR e = v_true - f (so on the wind: v_true vs f + ebar + Phi a):
a(s) = <e(s) - ebar, phi>, model_rmse = RMS(f + ebar + Phi a_hat(s + L) - v_true(s + L)),
persistence_rmse = the same with a(s) frozen (persistence of the error), and the extra column
forecast_rmse_mps = RMS(f(s + L) - v_true(s + L)) (the forecast alone). The span is cut at
every forecast issue (``error_dataset``), so a start and its leads lie in one forecast.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import xarray as xr

from romexp.conventions import HOUR
from romexp.data.contract import error_dataset, has_forecast, segments
from romexp.sim.backends import horizontal_rmse
from romexp.sim.truth import TrueWind


def forecast_skill(
    model, test: xr.Dataset, max_lead_h: float = 12.0, lead_step_h: float = 1.0, n_starts: int = 8, dt_s: float = 600.0
) -> pd.DataFrame:
    """DataFrame with columns lead_h, model_rmse_mps, persistence_rmse_mps (mean over starts), n_starts,
    and forecast_rmse_mps for an anchored model (module docstring)."""
    basis = model.basis_
    anchored = bool(getattr(model, "anchored", False)) and has_forecast(test)
    if anchored:
        test = error_dataset(test)
    truth = TrueWind(test, basis.components)
    t = truth.times
    leads = np.arange(0.0, max_lead_h + 1e-9, lead_step_h) * HOUR
    starts = []
    for seg in segments(test):
        ts = t[seg]
        last = ts[-1] - leads[-1]
        if last >= ts[0]:
            starts.extend(np.linspace(ts[0], last, max(1, n_starts)).tolist())
    if not starts:
        raise ValueError(
            f"forecast skill: the test span ({(t[-1] - t[0]) / HOUR:g} h) is shorter than "
            f"max_lead_h={max_lead_h}; lower max_lead_h"
        )
    if len(starts) > n_starts:
        starts = list(np.asarray(starts)[np.linspace(0, len(starts) - 1, n_starts).round().astype(int)])
    steps_per_lead = leads / dt_s
    n_steps = int(np.ceil(steps_per_lead[-1] - 1e-9))
    err_m = np.zeros((len(starts), leads.size))
    err_p = np.zeros_like(err_m)
    err_f = np.zeros_like(err_m)
    zero = np.zeros_like(basis.mean)
    for i, s in enumerate(starts):
        a0 = basis.project(truth.field(s))
        traj = model.forecast(a0, dt_s, n_steps)
        for j, L in enumerate(leads):
            idx = int(round(L / dt_s))
            true_field = truth.field(s + L)
            err_m[i, j] = horizontal_rmse(basis, traj[idx], true_field)
            err_p[i, j] = horizontal_rmse(basis, a0, true_field)
            if anchored:
                err_f[i, j] = _rms_h(basis, zero, true_field)
    out = {"lead_h": leads / HOUR, "model_rmse_mps": err_m.mean(0), "persistence_rmse_mps": err_p.mean(0)}
    if anchored:
        out["forecast_rmse_mps"] = err_f.mean(0)
    return pd.DataFrame({**out, "n_starts": len(starts)})


def _rms_h(basis, est: np.ndarray, field: np.ndarray) -> float:
    """Volume-weighted RMS (m/s) of the (u, v) difference of two fields (component, z, y, x)."""
    iu, iv = basis.component_index("u"), basis.component_index("v")
    w = basis.grid.cell_volume / basis.grid.volume
    d2 = (est[iu] - field[iu]) ** 2 + (est[iv] - field[iv]) ** 2
    return float(np.sqrt(np.sum(w * d2) / 2.0))


def skill_metrics(df: pd.DataFrame) -> dict[str, float]:
    """forecast_rmse_<L>h and persistence_rmse_<L>h metrics for each lead."""
    out = {}
    for _, row in df.iterrows():
        tag = f"{row.lead_h:g}h".replace(".", "p")
        out[f"forecast_rmse_{tag}"] = float(row.model_rmse_mps)
        out[f"persistence_rmse_{tag}"] = float(row.persistence_rmse_mps)
        if "forecast_rmse_mps" in df.columns:
            out[f"forecast_only_rmse_{tag}"] = float(row.forecast_rmse_mps)
    return out
