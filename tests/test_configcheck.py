import pytest
from omegaconf import OmegaConf

from romexp.configcheck import ConfigTypeError, check_node


def node(**kw):
    return OmegaConf.create({"_target_": "romexp.sim.scenario.Scenario", **kw})


def test_good_values_pass():
    check_node("scenario", node(duration_h=24, dt_min=10.0, alt_min_km=None, start_km=[1.0, 2.0], n_sensors=3))


@pytest.mark.parametrize("kw,match", [
    ({"duration_h": "abc"}, r"scenario.duration_h='abc': expected a number"),
    ({"n_sensors": 2.5}, r"scenario.n_sensors=2.5: expected an integer"),
    ({"agent_is_sensor": "yes"}, r"expected true or false"),
    ({"alt_min_km": "low"}, r"expected a number or null"),
    ({"start_km": 5.0}, r"scenario.start_km=5.0: expected .*list"),
    ({"durations_h": 24}, r"scenario.durations_h: not a parameter of Scenario; valid keys: duration_h"),
])
def test_bad_values_name_key_value_and_what_is_allowed(kw, match):
    with pytest.raises(ConfigTypeError, match=match):
        check_node("scenario", node(**kw))


def test_unimportable_target():
    with pytest.raises(ConfigTypeError, match="planner._target_"):
        check_node("planner", OmegaConf.create({"_target_": "romexp.planners.nope.Nope"}))
