"""The shipped planner options as plain mappings, their defaults list applied (``cost: quadratic``
-> the ``planner/cost/quadratic.yaml`` mapping under ``cost``), as Hydra composes them."""

from __future__ import annotations

from pathlib import Path

from omegaconf import OmegaConf

CONF = Path(__file__).resolve().parents[2] / "romexp" / "conf"
PLANNER_CONF = CONF / "planner"


def _compose(group_dir: Path, name: str) -> dict:
    node = OmegaConf.to_container(OmegaConf.load(group_dir / f"{name}.yaml"))
    assert isinstance(node, dict)
    out: dict = {}
    for entry in node.pop("defaults", []):
        if entry == "_self_":
            continue
        if isinstance(entry, str):  # another option of the same group
            out.update(_compose(group_dir, entry))
        else:
            ((sub, option),) = entry.items()
            out[sub] = _compose(group_dir / sub, option)
    out.update(node)
    return out


def planner_yaml(name: str) -> dict:
    """``romexp/conf/planner/<name>.yaml`` composed (its defaults list applied)."""
    return _compose(PLANNER_CONF, name)
