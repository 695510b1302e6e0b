"""Same config and seed -> the same metrics in a fresh process; another seed -> other noise.

Three tiny runs of the ``romexp`` command at once, each in a fresh interpreter with its own data
cache (so the built-in Navier-Stokes data are generated from scratch each time, too): seed 3
twice, seed 4 once. Forecast skill stays on (more numbers compared); only timings may differ.
"""

from __future__ import annotations

import json
import math
import subprocess

from helpers.cli import FAST, is_timing, romexp_cmd, romexp_env

ARGS = [a for a in FAST if a != "skill.enabled=false"] + ["tracking=none", "skill.n_starts=3"]


def test_same_seed_same_metrics_other_seed_other_noise(tmp_path):
    runs = {"a": 3, "b": 3, "c": 4}
    procs = {
        k: subprocess.Popen(
            romexp_cmd([*ARGS, f"seed={s}"], tmp_path / k, tracked=False),
            cwd=tmp_path,
            env=romexp_env(tmp_path / k / "cache"),
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        for k, s in runs.items()
    }
    errs = {k: p.communicate(timeout=300)[1] for k, p in procs.items()}
    assert all(p.returncode == 0 for p in procs.values()), {k: e[-2000:] for k, e in errs.items()}
    m = {k: json.loads((tmp_path / k / "run" / "metrics.json").read_text()) for k in runs}
    assert set(m["a"]) == set(m["b"]) == set(m["c"]) and "forecast_rmse_1h" in m["a"]
    timing = {k for k in m["a"] if is_timing(k)}
    assert timing >= {"runtime_s", "data_time_s", "fit_time_s", "solve_p50_ms", "solve_p95_ms", "solve_max_ms"}

    def same(x, y):
        return x == y or (isinstance(x, float) and math.isnan(x) and math.isnan(y))

    differ = [k for k in m["a"] if k not in timing and not same(m["a"][k], m["b"][k])]
    assert differ == [], {k: (m["a"][k], m["b"][k]) for k in differ}  # bit-identical
    noisy = [k for k in m["a"] if k not in timing and not same(m["a"][k], m["c"][k])]
    assert {"d_f_km", "field_rmse_mps", "u_rms_mps"} <= set(noisy)  # sensor noise moved the loop
    assert m["a"]["forecast_rmse_1h"] == m["c"]["forecast_rmse_1h"]  # model and data do not depend on it
