"""Per-job overhead of a ``romexp`` job: where the process time of a short job goes.

    .venv/bin/python benchmarks/overhead.py [--repeats 3]     (also part of make bench)

Runs the ``romexp`` command in fresh processes on the default data (cached), a 1-h scenario
(6 replans of the SQP), in variants: nothing optional (``tracking=none figures=false
skill.enabled=false``), then with tracking, figures or forecast skill switched on alone, the
single-run defaults (all three on); and one more job of a sweep (``-m seed=0,1,2,3`` minus
``-m seed=0``, over 3; the basic launcher runs the jobs in one process, so imports are paid once)
with the defaults (tracking on, figures and skill off) and with figures and skill on. The process
time (user + system CPU of the child, median over ``--repeats``) is split into imports
(``python -c 'import romexp.app, romexp.experiment'``),
the closed loop (its own ``runtime_s``), and the extra time of each optional part (its variant
minus the bare one). All variants log into one temporary store, initialized first, so MLflow's
schema migrations are not counted. Timings are never asserted (a shared, noisy machine).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
ROMEXP = str(Path(sys.executable).parent / "romexp")
BARE = ["tracking=none", "figures=false", "skill.enabled=false"]
VARIANTS = {
    "bare": BARE,
    "+tracking": ["figures=false", "skill.enabled=false"],
    "+figures": ["tracking=none", "figures=true", "skill.enabled=false"],
    "+skill": ["tracking=none", "figures=false", "skill.enabled=true"],
    "single-run defaults": [],
}
SWEEPS = {  # marginal process time of one more job in a sweep (basic launcher: the jobs share a process)
    "sweep job, figures+skill on": ["figures=true", "skill.enabled=true"],
    "sweep job, defaults": [],
}


def _cpu(cmd: list[str], cwd: Path) -> tuple[float, float]:
    """(process CPU s of the child, wall s)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    r = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, env={**os.environ, "MPLBACKEND": "Agg"})
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{r.stderr[-2000:]}")
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime), wall


def job_cmd(name: str, tmp: Path, i: int) -> tuple[list[str], Path]:
    extra = VARIANTS[name]
    out = tmp / f"{name.replace(' ', '_')}_{i}"
    common = ["scenario.duration_h=1"] + ([] if "tracking=none" in extra else [f"tracking.root={tmp}"])
    return [ROMEXP, *common, *extra, f"hydra.run.dir={out}"], out


def sweep_cmd(name: str, tmp: Path, seeds: str, i: int) -> list[str]:
    out = tmp / f"sweep_{name.replace(' ', '_').replace(',', '')}_{len(seeds.split(','))}_{i}"
    return [
        ROMEXP,
        "-m",
        "scenario.duration_h=1",
        f"tracking.root={tmp}",
        *SWEEPS[name],
        f"seed={seeds}",
        f"hydra.sweep.dir={out}",
    ]


def measure(repeats: int = 3) -> dict:
    res: dict[str, dict] = {}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        _cpu(job_cmd("+tracking", tmp, 99)[0], ROOT)  # store + data cache warm
        imports = [
            _cpu([sys.executable, "-c", "import romexp.app, romexp.experiment"], ROOT)[0] for _ in range(repeats)
        ]
        res["imports"] = {"cpu_s": float(np.median(imports))}
        for name in VARIANTS:
            cpu, wall, loop = [], [], []
            for i in range(repeats):
                cmd, run_dir = job_cmd(name, tmp, i)
                c, w = _cpu(cmd, ROOT)
                cpu.append(c)
                wall.append(w)
                loop.append(json.loads((run_dir / "metrics.json").read_text())["runtime_s"])
            res[name] = {
                "cpu_s": float(np.median(cpu)),
                "wall_s": float(np.median(wall)),
                "loop_s": float(np.median(loop)),
            }
        for name in SWEEPS:  # (4 jobs - 1 job) / 3: one more job of a sweep
            marg = [
                (_cpu(sweep_cmd(name, tmp, "0,1,2,3", i), ROOT)[0] - _cpu(sweep_cmd(name, tmp, "0", i), ROOT)[0]) / 3
                for i in range(repeats)
            ]
            res[name] = {"cpu_s": float(np.median(marg))}
    return res


def print_overhead(res: dict) -> None:
    bare = res["bare"]["cpu_s"]
    print("per-job overhead (1-h scenario job, default data, process CPU s, median):")
    print(f"  {'job':<22} {'process s':>9} {'wall s':>8}")
    for name in VARIANTS:
        r = res[name]
        print(f"  {name:<22} {r['cpu_s']:9.2f} {r['wall_s']:8.2f}")
    parts = {
        "imports": res["imports"]["cpu_s"],
        "loop (runtime_s)": res["bare"]["loop_s"],
        "tracking": res["+tracking"]["cpu_s"] - bare,
        "figures": res["+figures"]["cpu_s"] - bare,
        "skill": res["+skill"]["cpu_s"] - bare,
    }
    print(
        "  split: "
        + ", ".join(f"{k} {v:.2f} s" for k, v in parts.items())
        + f"; the rest of the bare job (Hydra, data load, fit, writing files) "
        f"{bare - parts['imports'] - parts['loop (runtime_s)']:.2f} s"
    )
    on, dflt = res["sweep job, figures+skill on"]["cpu_s"], res["sweep job, defaults"]["cpu_s"]
    print(
        f"  one more job of a sweep (romexp -m seed=0,1,2,3 minus seed=0, / 3): {dflt:.2f} s with the defaults, "
        f"{on:.2f} s with figures and skill on (ratio {dflt / on:.2f})"
    )


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args(argv)
    print_overhead(measure(a.repeats))


if __name__ == "__main__":
    main()
