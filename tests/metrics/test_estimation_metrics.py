import numpy as np
import pytest

from romexp.metrics import compute_metrics, estimation_metrics, path_wind_error, rmse_vs_time
from romexp.sim.loop import ClosedLoopResult


def _result(v_true, v_pred, field_rmse, dt=1800.0):
    K = len(v_true)
    return ClosedLoopResult(
        t=np.arange(K + 1) * dt,
        x=np.zeros((K + 1, 3)),
        u=np.zeros(K),
        v_true=np.asarray(v_true, float),
        v_pred=np.asarray(v_pred, float),
        field_rmse=np.asarray(field_rmse, float),
        solve_time=np.full(K, 1e-3),
        success=np.ones(K, bool),
        in_domain=np.ones(K + 1, bool),
        a_hat=np.zeros((K, 1)),
        a_true=np.zeros((K, 1)),
        target=np.zeros(2),
        radius=50e3,
        u_max=1.0,
    )


def test_path_and_field_rmse_by_hand():
    # errors at the agent (du, dv): (0, 0), (3, 4), (2, 0), (0, 0); w errors are ignored
    v_true = [[10, 0, 0], [0, 10, 0], [5, 5, 1], [1, 1, 0]]
    v_pred = [[10, 0, 5], [3, 14, 0], [7, 5, 0], [1, 1, 0]]
    res = _result(v_true, v_pred, [1.0, 2.0, 3.0, 5.0])
    np.testing.assert_allclose(path_wind_error(res), [0.0, 5 / np.sqrt(2), np.sqrt(2), 0.0])
    df = rmse_vs_time(res, bin_h=1.0)  # steps every 30 min: two per bin
    np.testing.assert_allclose(df.t_h, [0.0, 1.0])
    np.testing.assert_allclose(df.field_rmse_mps, [np.sqrt((1 + 4) / 2), np.sqrt((9 + 25) / 2)])
    np.testing.assert_allclose(df.path_wind_rmse_mps, [np.sqrt(25 / 4), np.sqrt(2 / 2)])
    assert df.n_steps.tolist() == [2, 2]
    m = estimation_metrics(res)
    assert m["path_wind_rmse_mps"] == pytest.approx(np.sqrt((12.5 + 2) / 4))
    assert m["path_wind_rmse_late_mps"] == pytest.approx(0.0)
    assert m["field_rmse_late_mps"] == pytest.approx(5.0)
    assert compute_metrics(res)["path_wind_rmse_mps"] == m["path_wind_rmse_mps"]
    with pytest.raises(ValueError, match="bin_h"):
        rmse_vs_time(res, bin_h=0)
