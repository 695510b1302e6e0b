"""Per-job overhead of a sweep with and without the fit cache (romexp.rom.cache; also in make bench).

    .venv/bin/python benchmarks/fit_cache.py [--jobs 8] [--data strato|default]

Runs one sweep ``romexp -m seed=0,...,N-1`` (basic launcher: the jobs share one process; tracking
on, into a temporary store) twice: ``fit_cache.enabled=false`` (every job fits) and with the cache
(an empty cache directory: the first job fits, the others load), and a one-job sweep of each for the
fixed cost of the process. The scenario is 1 h on the strato set (``experiment=strato_48h``,
``planner=hold``: the closed loop is short, so the overhead shows) when its data are present
($ROMEXP_STRATO_DIR or ../shared/data/strato), else the default data. Printed: the sweep's wall
time, the sum of the jobs' ``fit_time_s``, the cache hits, and the marginal wall time of one more
job, ((wall of N jobs) - (wall of 1 job)) / (N - 1), beside its closed loop (``runtime_s``) and
data loading (``data_time_s``). Timings are printed, never asserted (a shared, noisy machine).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
ROMEXP = str(Path(sys.executable).parent / "romexp")
STRATO = Path(os.environ.get("ROMEXP_STRATO_DIR") or ROOT / ".." / "shared" / "data" / "strato").resolve()


def scenario(data: str) -> list[str]:
    if data == "strato":
        return ["experiment=strato_48h", "planner=hold", "scenario.duration_h=1"]
    return ["scenario.duration_h=1", "planner=hold", "figures=false", "skill.enabled=false"]


def sweep(tmp: Path, tag: str, n: int, extra: list[str]) -> dict:
    out = tmp / f"{tag}_{n}"
    cmd = [
        ROMEXP,
        "-m",
        *extra,
        f"seed={','.join(map(str, range(n)))}",
        f"tracking.root={tmp}",
        f"hydra.sweep.dir={out}",
    ]
    t0 = time.perf_counter()
    r = subprocess.run(
        cmd, cwd=ROOT, capture_output=True, text=True, env={**os.environ, "ROMEXP_STRATO_DIR": str(STRATO)}
    )
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{r.stderr[-3000:]}")
    ms = [json.loads(p.read_text()) for p in sorted(out.glob("*/metrics.json"))]
    return {
        "wall_s": wall,
        "fit_s": float(sum(m["fit_time_s"] for m in ms)),
        "hits": int(sum(m.get("fit_cache_hit", 0) for m in ms)),
        "loop_s": float(np.mean([m["runtime_s"] for m in ms])),
        "data_s": float(np.mean([m["data_time_s"] for m in ms])),
        "jobs": len(ms),
    }


def measure(n: int, data: str) -> dict:
    res = {}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        base = scenario(data)
        sweep(tmp, "warm", 1, [*base, "fit_cache.enabled=false"])  # store, data cache, numba cache warm
        for name, cache in (("no cache", None), ("fit cache", tmp / "fits")):
            tag = name.replace(" ", "_")

            def opts(sub: str, cache=cache) -> list[str]:
                return ["fit_cache.enabled=false"] if cache is None else [f"fit_cache.dir={cache}_{sub}"]

            one = sweep(tmp, tag + "_one", 1, [*base, *opts("one")])  # a fresh cache: the one job fits
            many = sweep(tmp, tag, n, [*base, *opts("many")])
            res[name] = {**many, "marginal_s": (many["wall_s"] - one["wall_s"]) / max(n - 1, 1)}
    return res


def print_fit_cache(res: dict, n: int, data: str) -> None:
    print(f"fit cache: a sweep of {n} jobs, 1-h {data} scenario, planner=hold (wall s)")
    print(
        f"  {'':<10} {'sweep s':>8} {'sum fit_time_s':>15} {'hits':>5} {'one more job s':>15} "
        f"{'loop s':>7} {'data s':>7} {'beyond loop s':>14}"
    )
    for name, r in res.items():
        print(
            f"  {name:<10} {r['wall_s']:8.1f} {r['fit_s']:15.2f} {r['hits']:5d} {r['marginal_s']:15.2f} "
            f"{r['loop_s']:7.2f} {r['data_s']:7.2f} {r['marginal_s'] - r['loop_s']:14.2f}"
        )


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--jobs", type=int, default=8)
    ap.add_argument("--data", choices=("strato", "default"), default="strato" if STRATO.is_dir() else "default")
    a = ap.parse_args(argv)
    print_fit_cache(measure(a.jobs, a.data), a.jobs, a.data)


if __name__ == "__main__":
    main()
