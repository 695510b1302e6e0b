"""The typed config check (romexp.configcheck) on the shipped planner yaml, nested qp included."""

import pytest
from omegaconf import OmegaConf

from helpers.configs import CONF, planner_yaml
from romexp.configcheck import ConfigTypeError, check_node
from romexp.experiment import ConfigError, build

MPC = ("sqp", "rti")


def load(name):
    return OmegaConf.create(planner_yaml(name))


@pytest.mark.parametrize("name", MPC)
def test_shipped_planner_yaml_passes(name):
    check_node("planner", load(name))


@pytest.mark.parametrize("name", MPC)
def test_every_key_of_the_planner_and_its_qp_is_type_checked(name):
    """A value of the wrong type under ANY key (planner or nested qp) fails naming that key."""
    cfg = load(name)
    keys = [k for k in cfg if k not in ("_target_", "qp", "cost")]
    keys += [f"{sub}.{k}" for sub in ("qp", "cost") for k in cfg[sub] if k != "_target_"]
    assert len(keys) >= 20
    for key in keys:
        bad = load(name)
        value = OmegaConf.select(bad, key)
        OmegaConf.update(bad, key, "abc" if isinstance(value, (int, float)) else 3, merge=False)
        with pytest.raises(ConfigTypeError, match=rf"^planner\.{key}="):
            check_node("planner", bad)


@pytest.mark.parametrize("name", MPC)
@pytest.mark.parametrize("key, valid", [("n_startz", "horizon_h"), ("qp.tolerance", "tol, max_iter")])
def test_unknown_keys_fail_listing_the_valid_ones(name, key, valid):
    bad = load(name)
    OmegaConf.update(bad, key, 1, force_add=True)
    with pytest.raises(ConfigTypeError, match=rf"planner\.{key}: not a parameter of \w+; valid keys: .*{valid}"):
        check_node("planner", bad)


def test_rti_refuses_sqp_only_keys():
    bad = load("rti")
    bad.n_screen = 2
    with pytest.raises(ConfigTypeError, match=r"planner\.n_screen: not a parameter of RTIPlanner"):
        check_node("planner", bad)


def test_conic_plugin_component_and_a_wrong_target():
    cfg = load("sqp")
    cfg.qp = {"_target_": "romexp.planners.qp.conic.ConicQP", "plugin": "daqp"}
    check_node("planner", cfg)
    cfg.qp.plugin = 5
    with pytest.raises(ConfigTypeError, match=r"planner\.qp\.plugin=5: expected a string"):
        check_node("planner", cfg)
    cfg.qp = {"_target_": "romexp.planners.qp.ipm.CumsumIPX"}
    with pytest.raises(ConfigTypeError, match=r"planner\.qp\._target_='romexp.planners.qp.ipm.CumsumIPX'"):
        check_node("planner", cfg)


def test_a_qp_typo_fails_when_the_components_are_built_before_any_data(tmp_path):
    """build() (run before the data are loaded) refuses a misspelt QP shorthand and plugin."""
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=str(CONF), version_base=None):
        cfg = compose(config_name="config", overrides=["planner=sqp", "planner.qp=qpoasis"])
    with pytest.raises(ConfigError, match=r"planner .*qp='qpoasis': not a QP solver; use one of ipm, qpoases"):
        build(cfg)
    cfg.planner.qp = {"_target_": "romexp.planners.qp.conic.ConicQP", "plugin": "qpoasis"}
    with pytest.raises(ConfigError, match=r"qp.plugin='qpoasis': not a supported CasADi conic plugin"):
        build(cfg)
