"""Per-job overhead of a sweep with and without the fit and data caches (also in make bench).

    .venv/bin/python benchmarks/fit_cache.py [--jobs 10] [--data strato|default] [--launcher basic|joblib]

Runs one sweep ``romexp -m seed=0,...,N-1`` (basic launcher: the jobs share one process; joblib:
two worker processes; tracking on, into a temporary store) in three set-ups: no cache
(``fit_cache.enabled=false data_cache.enabled=false``: every job loads the data files and fits),
the fit cache alone (``data_cache.enabled=false``: every job loads the data files) and both caches
(the defaults), each cache empty at the start, and a one-job sweep of each for the fixed cost of
the process. The scenario is 1 h on the strato set (``experiment=strato_48h``, ``planner=hold``:
the closed loop is short, so the overhead shows) when its data are present ($ROMEXP_STRATO_DIR or
../shared/data/strato), else the default data.

The per-job overhead beyond the closed loop is measured in each job (``romexp.experiment.JOB_TIME_DOC``):
``overhead_s`` = ``job_time_s`` (the job's wall time, from the start of ``run_experiment`` to just
before its metrics are logged) - ``runtime_s`` (the closed loop's own time); printed as the median
over the jobs after the first (the first fits and fills the caches) and their maximum. Beside it,
the sweep's marginal wall time of one more job, ((wall of N jobs) - (wall of 1 job)) / (N - 1),
minus its closed loop: that also holds what happens outside the job (Hydra composing each job's
config, twice with the basic sweeper; the last store calls). Timings are printed, never asserted
(a shared, noisy machine: the load average is printed).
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


def sweep(tmp: Path, tag: str, n: int, extra: list[str], launcher: str = "basic") -> dict:
    out = tmp / f"{tag}_{n}"
    cmd = [
        ROMEXP,
        "-m",
        *extra,
        *(["hydra/launcher=joblib", "hydra.launcher.n_jobs=2"] if launcher == "joblib" else []),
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
    ms = [json.loads(p.read_text()) for p in sorted(out.glob("*/metrics.json"), key=lambda p: int(p.parent.name))]
    later = [m["overhead_s"] for m in ms[1:]] or [m["overhead_s"] for m in ms]
    return {
        "overhead_s": float(np.median(later)),
        "overhead_max_s": float(np.max(later)),
        "data_hits": int(sum(m.get("data_cache_hit", 0) for m in ms)),
        "wall_s": wall,
        "fit_s": float(sum(m["fit_time_s"] for m in ms)),
        "hits": int(sum(m.get("fit_cache_hit", 0) for m in ms)),
        "loop_s": float(np.mean([m["runtime_s"] for m in ms])),
        "data_s": float(np.mean([m["data_time_s"] for m in ms])),
        "jobs": len(ms),
    }


SETUPS = {
    "no cache": ["fit_cache.enabled=false", "data_cache.enabled=false"],
    "fit cache": ["data_cache.enabled=false"],
    "fit + data cache": [],
}


def measure(n: int, data: str, launcher: str = "basic") -> dict:
    res = {}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        base = scenario(data)
        sweep(tmp, "warm", 1, [*base, *SETUPS["no cache"]])  # store, numba cache warm
        for name, extra in SETUPS.items():
            tag = name.replace(" ", "_").replace("+", "")

            def opts(sub: str, extra=extra, tag=tag) -> list[str]:  # empty caches of their own
                return [
                    *extra,
                    f"fit_cache.dir={tmp / tag / sub / 'fits'}",
                    f"data_cache.dir={tmp / tag / sub / 'data'}",
                ]

            one = sweep(tmp, tag + "_one", 1, [*base, *opts("one")], launcher)
            many = sweep(tmp, tag, n, [*base, *opts("many")], launcher)
            res[name] = {**many, "marginal_s": (many["wall_s"] - one["wall_s"]) / max(n - 1, 1)}
    return res


def print_fit_cache(res: dict, n: int, data: str, launcher: str = "basic") -> None:
    print(
        f"per-job overhead: a sweep of {n} jobs ({launcher} launcher), 1-h {data} scenario, planner=hold (wall s; "
        f"{_uptime()})"
    )
    print(
        f"  {'':<17} {'sweep s':>8} {'sum fit_time_s':>15} {'fit/data hits':>14} {'loop s':>7} {'data s':>7} "
        f"{'overhead_s (max)':>17} {'one more job s':>15} {'its beyond loop':>16}"
    )
    for name, r in res.items():
        hits = f"{r['hits']}/{r['data_hits']}"
        over = f"{r['overhead_s']:.2f} ({r['overhead_max_s']:.2f})"
        print(
            f"  {name:<17} {r['wall_s']:8.1f} {r['fit_s']:15.2f} {hits:>14} {r['loop_s']:7.2f} {r['data_s']:7.2f} "
            f"{over:>17} {r['marginal_s']:15.2f} {r['marginal_s'] - r['loop_s']:16.2f}"
        )
    print(
        "  overhead_s: job_time_s - runtime_s measured in each job, median (max) over the jobs after the first; "
        "one more job: (wall of N jobs - wall of 1) / (N - 1), Hydra's composing included"
    )


def _uptime() -> str:
    try:
        return "load average " + " ".join(Path("/proc/loadavg").read_text().split()[:3])
    except OSError:
        return "load average unknown"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--jobs", type=int, default=10)
    ap.add_argument("--data", choices=("strato", "default"), default="strato" if STRATO.is_dir() else "default")
    ap.add_argument("--launcher", choices=("basic", "joblib"), default="basic")
    a = ap.parse_args(argv)
    print_fit_cache(measure(a.jobs, a.data, a.launcher), a.jobs, a.data, a.launcher)


if __name__ == "__main__":
    main()
