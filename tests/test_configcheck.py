from collections.abc import Sequence

import pytest
from omegaconf import OmegaConf

from romexp.configcheck import ConfigTypeError, check_node


def node(**kw):
    return OmegaConf.create({"_target_": "romexp.sim.scenario.Scenario", **kw})


def test_good_values_pass():
    check_node("scenario", node(duration_h=24, dt_min=10.0, alt_min_km=None, start_km=[1.0, 2.0], n_sensors=3))


@pytest.mark.parametrize(
    "kw,match",
    [
        ({"duration_h": "abc"}, r"scenario.duration_h='abc': expected a number"),
        ({"n_sensors": 2.5}, r"scenario.n_sensors=2.5: expected an integer"),
        ({"agent_is_sensor": "yes"}, r"expected true or false"),
        ({"alt_min_km": "low"}, r"expected a number or null"),
        ({"start_km": 5.0}, r"scenario.start_km=5.0: expected .*list"),
        ({"durations_h": 24}, r"scenario.durations_h: not a parameter of Scenario; valid keys: duration_h"),
    ],
)
def test_bad_values_name_key_value_and_what_is_allowed(kw, match):
    with pytest.raises(ConfigTypeError, match=match):
        check_node("scenario", node(**kw))


def test_unimportable_target():
    with pytest.raises(ConfigTypeError, match=r"planner\._target_"):
        check_node("planner", OmegaConf.create({"_target_": "romexp.planners.nope.Nope"}))


class _Seq:
    def __init__(
        self,
        gammas: "Sequence[float]" = (1.0,),
        names: "list[str] | None" = None,
        pair: "tuple[float, float]" = (0.0, 1.0),
    ):
        pass


class _Outer:
    def __init__(self, inner: "dict | None" = None, rate: float = 1.0):
        pass


def _seq_node(**kw):
    return OmegaConf.create({"_target_": f"{__name__}._Seq", **kw})


def test_sequence_items_are_checked():
    """typing.get_origin(Sequence[float]) is collections.abc.Sequence, never typing.Sequence:
    the check must still recognise the sequence and check every item."""
    check_node("flow_model", _seq_node(gammas=[1, 2.5], names=["a"], pair=[1, 2]))
    with pytest.raises(ConfigTypeError, match=r"flow_model.gammas=.*expected a list of numbers"):
        check_node("flow_model", _seq_node(gammas=[1.0, "big"]))
    with pytest.raises(ConfigTypeError, match=r"flow_model.gammas=3.0: expected a list of numbers"):
        check_node("flow_model", _seq_node(gammas=3.0))
    with pytest.raises(ConfigTypeError, match=r"flow_model.names=.*expected a list of strings or null"):
        check_node("flow_model", _seq_node(names=[1]))


def test_real_sequence_annotation_of_a_component_is_checked():
    """OpInf's regularizers are annotated Sequence[float]: a string item is refused by name."""
    from romexp.rom import opinf

    node = OmegaConf.create({"_target_": "romexp.rom.opinf.OpInf", "regularizers": [1e-6, "x"]})
    assert "Sequence" in str(__import__("inspect").signature(opinf.OpInf.__init__))
    with pytest.raises(ConfigTypeError, match=r"flow_model.regularizers="):
        check_node("flow_model", node)


def test_nested_component_is_checked_against_its_own_class():
    inner = {"_target_": f"{__name__}._Seq", "gammas": ["x"]}
    with pytest.raises(ConfigTypeError, match=r"planner.inner.gammas="):
        check_node("planner", OmegaConf.create({"_target_": f"{__name__}._Outer", "inner": inner}))
    with pytest.raises(ConfigTypeError, match=r"planner.inner.nope: not a parameter of _Seq"):
        check_node(
            "planner",
            OmegaConf.create({"_target_": f"{__name__}._Outer", "inner": {"_target_": f"{__name__}._Seq", "nope": 1}}),
        )
