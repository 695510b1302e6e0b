"""Leaving the data box: the time past each face, logged once per run and in the metrics."""

from __future__ import annotations

import logging
import sys
from pathlib import Path

import numpy as np
import pytest

from romexp.sim.domain import FACES, domain_exit, exit_message


def test_fractions_past_each_face():
    box = (-10.0, 10.0, -5.0, 5.0)
    x = np.array([[0, 0], [11, 0], [12, 6], [-11, 0], [0, -6], [0, 0], [0, 0], [9.99, 4.99]], float)
    s = domain_exit(x, box)
    assert s == {"outside": 4 / 8, "west": 1 / 8, "east": 2 / 8, "south": 1 / 8, "north": 1 / 8}
    msg = exit_message(s)
    assert msg.startswith(
        "the agent was outside the data box 50.0 % of the time (past the face: west 12.5 %, "
        "east 25.0 %, south 12.5 %, north 12.5 %)"
    )
    assert exit_message(domain_exit(x[[0, 5, 6, 7]], box)) is None
    with pytest.raises(ValueError, match="expected"):
        domain_exit(np.zeros(3), box)


def test_closed_loop_that_leaves_the_box_logs_it_once(tmp_path, caplog):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "data"))
    from helpers.era5_files import write_era5
    from romexp.data.era5 import ERA5Source
    from romexp.estimators.open_loop import OpenLoopEstimator
    from romexp.metrics import compute_metrics
    from romexp.planners.baselines import HoldPlanner
    from romexp.rom.persistence import Persistence
    from romexp.sim import Scenario, run_closed_loop

    data = ERA5Source(str(write_era5(tmp_path / "f.nc"))).load()
    model = Persistence(n_modes=2).fit(data.train)
    sc = Scenario(duration_h=5.0, dt_min=30.0, radius_km=30.0, start_alt_km=17.0, n_sensors=0)
    with caplog.at_level(logging.WARNING, logger="romexp.sim.domain"):
        res = run_closed_loop(data, model, OpenLoopEstimator(), HoldPlanner(horizon_h=1.0), sc)
    recs = [r for r in caplog.records if r.name == "romexp.sim.domain"]
    assert len(recs) == 1, [r.message for r in recs]
    x = data.test["x"].values
    east = np.mean(res.x[:, 0] > x[-1])
    assert east > 0.2  # ~20 m/s westerly at 17 km: it leaves by the east face
    assert res.out_of_domain["east"] == pytest.approx(east)
    assert res.out_of_domain["outside"] == pytest.approx(np.mean(~res.in_domain))
    assert f"east {100 * east:.1f} %" in recs[0].getMessage()
    m = compute_metrics(res)
    assert {f"out_{f}_frac" for f in FACES} <= set(m) and m["out_east_frac"] == pytest.approx(east)
