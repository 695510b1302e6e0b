"""The optional forecast of the dataset contract: validation and the helpers."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "sim"))
from helpers.forecast_case import forecast_dataset
from romexp.data.contract import (
    DatasetError,
    error_dataset,
    forecast_fields,
    has_forecast,
    segments,
    stack_velocity,
    validate_dataset,
)


@pytest.fixture
def ds(grid):
    return forecast_dataset(grid, n=10, every=4)


def test_helpers(ds):
    assert has_forecast(ds) and not has_forecast(ds.drop_vars("forecast_v"))
    F = forecast_fields(ds)
    assert F.shape == (10, 2, *ds["u"].shape[1:])
    np.testing.assert_array_equal(F[:, 1], ds["forecast_v"].values)
    e = error_dataset(ds)
    assert not any(v.startswith("forecast_") for v in e.data_vars)
    np.testing.assert_array_equal(stack_velocity(e), stack_velocity(ds) - F)
    assert e.attrs["forecast_issue_time"] == 0.0 and e["u"].attrs == ds["u"].attrs
    # a segment never spans two forecasts (issues at snapshots 0, 4, 8)
    assert [(s.start, s.stop) for s in segments(e)] == [(0, 4), (4, 8), (8, 10)]
    validate_dataset(e, "error")
    validate_dataset(ds, "with forecast")


def test_error_dataset_refines_existing_segments(ds):
    seg = np.array([0] * 6 + [1] * 4)
    e = error_dataset(ds.assign_coords(segment=("time", seg)))
    assert [(s.start, s.stop) for s in segments(e)] == [(0, 4), (4, 6), (6, 8), (8, 10)]


@pytest.mark.parametrize(
    "edit,match",
    [
        (lambda d: d.drop_vars("forecast_v"), r"^bad: variable 'forecast_v' is missing"),
        (
            lambda d: d.assign(forecast_u=d["forecast_u"].transpose("time", "x", "y", "z")),
            r"^bad: variable 'forecast_u' has dims \('time', 'x', 'y', 'z'\)",
        ),
        (lambda d: d.assign(forecast_u=d["forecast_u"].isel(time=0)), r"^bad: variable 'forecast_u' has dims"),
        (lambda d: d.assign(forecast_w=d["forecast_u"]), r"^bad: variable 'forecast_w' is present but 'w' is not"),
        (lambda d: d.assign_attrs(forecast_issue_time="noon"), r"attribute 'forecast_issue_time'='noon'"),
    ],
)
def test_bad_forecast_is_one_clear_line(ds, edit, match):
    with pytest.raises(DatasetError, match=match) as e:
        validate_dataset(edit(ds), "bad")
    assert "\n" not in str(e.value)


def test_nan_and_units_in_the_forecast(ds):
    bad = ds.copy(deep=True)
    bad["forecast_v"].values[2, 0, 0, 0] = np.nan
    with pytest.raises(DatasetError, match=r"'forecast_v' has 1 NaN"):
        validate_dataset(bad, "bad")
    bad = ds.copy(deep=True)
    bad["forecast_u"].attrs["units"] = "knots"
    with pytest.raises(DatasetError, match=r"'forecast_u' has units 'knots'"):
        validate_dataset(bad, "bad")
    with pytest.raises(DatasetError, match="has no forecast"):
        error_dataset(ds.drop_vars(["forecast_u", "forecast_v"]))
