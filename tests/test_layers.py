"""The package's import structure: no import cycle, no import that climbs up the layers, one per-step
module shared by the closed loop and the agent, and an agent that uses public names only."""

from __future__ import annotations

import ast

import pytest

from helpers.imports import ROOT, cycles, graph

# lower layers first; a module may import its own layer or lower ones (most specific prefix wins)
LAYERS = [
    # romexp.paths, .console, .presets: leaves (no romexp import) used from the data layer upwards;
    # romexp.filecache: the data and fit caches' shared parts (it reads romexp.kernels' tag only)
    (
        "romexp.conventions",
        "romexp.errors",
        "romexp.threads",
        "romexp.interrupts",
        "romexp.kernels",
        "romexp.paths",
        "romexp.console",
        "romexp.presets",
        "romexp.filecache",
    ),
    ("romexp.data", "romexp.configcheck", "romexp.sim.actuator"),
    ("romexp.interfaces", "romexp.rom"),
    ("romexp.estimators", "romexp.planners"),
    ("romexp.sim",),
    ("romexp.metrics", "romexp.plots", "romexp.agent"),
    ("romexp.experiment", "romexp.tracking", "romexp.cli"),
    ("romexp.app", "romexp.report", "romexp.skill_app", "romexp"),
]


def layer(module: str) -> int:
    best, depth = None, -1
    for i, prefixes in enumerate(LAYERS):
        for p in prefixes:
            if (module == p or module.startswith(p + ".")) and p.count(".") > depth:
                best, depth = i, p.count(".")
    assert best is not None, f"{module}: not in LAYERS"
    return best


@pytest.fixture(scope="module")
def g():
    return graph()


def test_no_import_cycle(g):
    assert cycles(g) == []


def test_no_upward_import(g):
    up = sorted((a, b) for a, deps in g.items() for b in deps if layer(b) > layer(a))
    assert up == []


def test_the_former_cycle_and_back_edges_are_gone(g):
    assert "romexp.planners.oracle" not in g
    assert "romexp.interfaces" not in g["romexp.data"]  # data/__init__ re-exported FlowSource
    assert not any(d.startswith("romexp.planners.sqp") for d in g["romexp.planners.dp"])


def test_loop_and_agent_share_the_step_module(g):
    assert "romexp.sim.step" in g["romexp.sim.loop"]
    assert "romexp.sim.step" in g["romexp.agent.navigator"]
    assert "romexp.sim.loop" not in g["romexp.agent.navigator"]
    assert len((ROOT / "sim" / "loop.py").read_text().splitlines()) <= 350


def test_the_agent_uses_public_names_only():
    private = []
    for path in (ROOT / "agent").glob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("romexp"):
                private += [f"{path.name}: from {node.module} import {a.name}" for a in node.names if a.name[0] == "_"]
            elif isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__"):
                owner = node.value
                if not (isinstance(owner, ast.Name) and owner.id in ("self", "cls", "nav")):
                    private.append(f"{path.name}:{node.lineno}: {ast.unparse(node)}")
    assert private == []
