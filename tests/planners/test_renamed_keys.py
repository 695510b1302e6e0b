"""``n_levels`` meant four things in four planners; each has its own name now, and the old key is
one line naming the new one for that planner (configs: ``romexp.configcheck``; the command line:
``romexp.cli``)."""

from __future__ import annotations

import pytest
from omegaconf import OmegaConf

from helpers.configs import planner_yaml
from romexp.app import CONF_DIR
from romexp.cli import check_overrides
from romexp.configcheck import check_node
from romexp.errors import ConfigTypeError, RomexpError

NEW = {"sqp": "n_level_starts", "rti": "n_level_starts", "dp": "n_commands", "dp_forward": "n_commands",
       "greedy": "n_candidates"}  # fmt: skip


@pytest.mark.parametrize("option,new", sorted(NEW.items()))
def test_the_old_key_in_a_config_names_the_new_one(option, new):
    cfg = planner_yaml(option)
    assert new in cfg and "n_levels" not in cfg
    cfg["n_levels"] = cfg.pop(new)
    node = OmegaConf.create(cfg)
    with pytest.raises(
        ConfigTypeError, match=rf"^planner\.n_levels: renamed planner\.{new} in \w+Planner; write {new}:"
    ):
        check_node("planner", node)


@pytest.mark.parametrize("option,new", sorted(NEW.items()))
def test_the_old_key_on_the_command_line_names_the_new_one(option, new):
    with pytest.raises(
        SystemExit, match=rf"planner \({option}\) renamed 'n_levels' to '{new}'; write planner\.{new}=3"
    ):
        check_overrides([f"planner={option}", "planner.n_levels=3"], CONF_DIR)
    check_overrides([f"planner={option}", f"planner.{new}=3"], CONF_DIR)  # the new name passes


def test_a_key_of_no_planner_is_still_an_unknown_key():
    node = OmegaConf.create({**planner_yaml("hold"), "n_levels": 3})  # hold never had it
    with pytest.raises(RomexpError, match=r"planner\.n_levels: not a parameter of HoldPlanner"):
        check_node("planner", node)
