"""scenario.start_random_km: a seeded uniform start in the disc around the target; the strato preset."""

from __future__ import annotations

import numpy as np
import pytest

from helpers.models import small_grid
from romexp.sim.scenario import Scenario, ScenarioError


def test_random_start_is_uniform_in_the_disc_and_seeded():
    g = small_grid()
    starts = np.array(
        [
            Scenario(start_random_km=25.0, start_seed=s, target_km=(30.0, -20.0), start_alt_km=20.0).start(g)
            for s in range(4000)
        ]
    )
    d = np.hypot(starts[:, 0] / 1e3 - 30.0, starts[:, 1] / 1e3 + 20.0)
    assert d.max() <= 25.0 + 1e-9 and np.all(starts[:, 2] == 20e3)
    # uniform in area: P(d < r) = (r / R)^2, the mean of (d / R)^2 is 1/2, the mean angle vector 0
    for r in (10.0, 17.5):
        assert np.mean(d < r) == pytest.approx((r / 25.0) ** 2, abs=0.03)
    ang = np.arctan2(starts[:, 1] / 1e3 + 20.0, starts[:, 0] / 1e3 - 30.0)
    assert abs(np.mean(np.cos(ang))) < 0.05 and abs(np.mean(np.sin(ang))) < 0.05
    a = Scenario(start_random_km=25.0, start_seed=7).start(g)
    np.testing.assert_array_equal(a, Scenario(start_random_km=25.0, start_seed=7).start(g))
    assert not np.array_equal(a, Scenario(start_random_km=25.0, start_seed=8).start(g))


@pytest.mark.parametrize(
    "kw, key",
    [
        ({"start_random_km": -1.0}, "start_random_km"),
        ({"start_random_km": 5.0, "start_km": (1.0, 2.0)}, "start_km"),
        ({"start_seed": 1.5}, "start_seed"),
    ],
)
def test_random_start_bad_values(kw, key):
    with pytest.raises(ScenarioError, match=f"scenario.{key}"):
        Scenario(**kw)


def test_strato_preset_composes_with_the_realistic_settings():
    from hydra import compose, initialize_config_dir

    from romexp.app import CONF_DIR
    from romexp.experiment import build

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("config", overrides=["experiment=strato_48h", "seed=3", "data.test_episode=12"])
    parts = build(cfg)
    sc = parts["scenario"]
    assert sc.n_steps == 47 * 6 and sc.start_seed == 3 and sc.start_random_km == 25.0 and sc.n_sensors == 0
    assert type(sc.actuator).__name__ == "RateTable" and not sc.actuator.discrete
    assert parts["data"].test_episode == 12 and type(parts["flow_model"]).__name__ == "ForecastAnchored"
    assert parts["flow_model"].error_model.modes == "stationary"
    assert cfg.skill.enabled is None and cfg.figures is None  # single run: on, sweep: off (config.yaml)
