"""Golden metrics: the default pipeline on a tiny config gives the numbers recorded in
tests/golden/tiny_metrics.json (timings excluded), within a tolerance that admits BLAS
round-off across machines but not a changed algorithm or default.

Refresh after an intended change of numbers (and say why in the commit):

    ROMEXP_REFRESH_GOLDEN=1 .venv/bin/python -m pytest -q tests/test_golden.py
"""

from __future__ import annotations

import json
import math
import os
import subprocess
from pathlib import Path

from romexp_cli import FAST, is_timing, romexp_cmd, romexp_env

GOLDEN = Path(__file__).parent / "golden" / "tiny_metrics.json"
ARGS = [*FAST, "tracking=none", "seed=1", "scenario.duration_h=2", "data.test_hours=4"]
RTOL, ATOL = 2e-3, 1e-6
# counts and flags compared exactly
EXACT = ("n_modes", "horizon_steps", "solver_failures", "rom_blowups")


def _run(tmp_path: Path) -> dict:
    p = subprocess.run(
        romexp_cmd(ARGS, tmp_path, tracked=False),
        cwd=tmp_path,
        env=romexp_env(tmp_path / "cache"),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr[-3000:]
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    return {k: v for k, v in m.items() if not is_timing(k)}


def test_tiny_default_pipeline_matches_the_golden_metrics(tmp_path):
    got = _run(tmp_path)
    if os.environ.get("ROMEXP_REFRESH_GOLDEN"):
        GOLDEN.write_text(json.dumps(got, indent=2, sort_keys=True) + "\n")
    want = json.loads(GOLDEN.read_text())
    assert set(got) >= set(want), f"metrics missing: {sorted(set(want) - set(got))}"
    bad = {}
    for k, w in want.items():
        g = got[k]
        if isinstance(w, float) and math.isnan(w):
            ok = isinstance(g, float) and math.isnan(g)
        elif k in EXACT:
            ok = g == w
        else:
            ok = math.isclose(g, w, rel_tol=RTOL, abs_tol=ATOL)
        if not ok:
            bad[k] = (g, w)
    assert not bad, f"metrics moved from the golden values (got, golden): {bad}; refresh: see module doc"
