"""Estimation quality of one closed loop: the wind the agent was given vs the wind it met.

Both errors are RMS per horizontal component (m/s), like the loop's ``field_rmse``:
- field RMSE at t_k (recorded by the loop): volume-weighted over the grid,
      e_field(t_k) = sqrt( sum_g w_g |v_h,est - v_h,true|^2 / 2 );
- path wind RMSE: at the agent's position x_k only, from ``ClosedLoopResult.v_pred`` (the
  estimated wind there) and ``v_true``,
      e_path(t_k) = sqrt( |v_h,pred(x_k) - v_h,true(x_k)|^2 / 2 ),
  the error that steers the planner where the agent actually is.
Summaries: ``rmse_vs_time`` bins both over windows of ``bin_h`` hours (RMS within a bin);
``estimation_metrics`` gives the whole-run RMS and that of the last quarter of the steps
(the estimate after its spin-up).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from romexp.conventions import HOUR


def path_wind_error(result) -> np.ndarray:
    """e_path(t_k) (K,) m/s: per-component RMS of the horizontal wind error at the agent."""
    d = np.asarray(result.v_pred, float)[:, :2] - np.asarray(result.v_true, float)[:, :2]
    return np.sqrt(np.sum(d**2, axis=1) / 2.0)


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if x.size else float("nan")


def rmse_vs_time(result, bin_h: float = 1.0) -> pd.DataFrame:
    """Columns t_h (bin start), field_rmse_mps, path_wind_rmse_mps, n_steps: RMS over each bin."""
    if not bin_h > 0:
        raise ValueError(f"bin_h={bin_h!r}: must be > 0")
    t = np.asarray(result.t, float)[: np.size(result.u)]
    t = t - t[0] if t.size else t
    field, path = np.asarray(result.field_rmse, float), path_wind_error(result)
    idx = np.floor(t / (bin_h * HOUR) + 1e-9).astype(int)
    rows = [(b * bin_h, _rms(field[idx == b]), _rms(path[idx == b]), int(np.sum(idx == b))) for b in np.unique(idx)]
    return pd.DataFrame(rows, columns=["t_h", "field_rmse_mps", "path_wind_rmse_mps", "n_steps"])


def estimation_metrics(result) -> dict[str, float]:
    """path_wind_rmse_mps (whole run), and *_late_mps over the last quarter of the steps."""
    field, path = np.asarray(result.field_rmse, float), path_wind_error(result)
    late = slice(int(np.floor(0.75 * path.size)), None)
    return {
        "path_wind_rmse_mps": _rms(path),
        "path_wind_rmse_late_mps": _rms(path[late]),
        "field_rmse_late_mps": _rms(field[late]),
    }
