import numpy as np
import pandas as pd
import pytest

from romexp.tracking.summary import aggregate, markdown_table


def test_aggregate_mean_std_over_seeds():
    df = pd.DataFrame(
        {
            "planner.horizon_h": ["6", "6", "1.5"],
            "seed": ["0", "1", "0"],
            "d_f_km": [10.0, 14.0, 50.0],
            "twr50": [0.5, 0.7, 0.1],
        }
    )
    agg = aggregate(df, ["planner.horizon_h"], metrics=("d_f_km", "twr50"))
    assert list(agg["planner.horizon_h"]) == [1.5, 6.0]  # numeric order, not string order
    row = agg[agg["planner.horizon_h"] == 6.0].iloc[0]
    assert row.d_f_km_mean == 12.0 and row.d_f_km_std == pytest.approx(np.std([10, 14], ddof=1))
    assert row.n_runs == 2
    md = markdown_table(agg, ["planner.horizon_h"], metrics=("d_f_km", "twr50"))
    assert "| 6 | 12 ± 2.8 | 0.6 ± 0.14 | 2 |" in md
    assert "| 1.5 | 50 | 0.1 | 1 |" in md
    # the standard error of the mean: std / sqrt(n) = 2.83 / sqrt(2) = 2
    sem = markdown_table(agg, ["planner.horizon_h"], metrics=("d_f_km", "twr50"), stat="sem")
    assert "| 6 | 12 ± 2 | 0.6 ± 0.1 | 2 |" in sem
    with pytest.raises(ValueError, match="stat"):
        markdown_table(agg, ["planner.horizon_h"], stat="var")


def test_unknown_group_key_names_available_ones():
    df = pd.DataFrame({"planner.horizon_h": ["6"], "d_f_km": [1.0]})
    with pytest.raises(KeyError, match=r"planner\.horizon_h"):
        aggregate(df, ["planner.horizon"])
