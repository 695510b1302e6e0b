"""Navigation on the built-in identical-twin experiment (experiment=twin): the planner x estimator
matrix of ``benchmarks/navigation.py`` on the Navier-Stokes twin, one run per seed (the seed draws
the start inside the station and the sensor noise), tables of mean +- SEM over the seeds.

    python benchmarks/twin_navigation.py [--seeds 0,1,2,3,4] [--jobs 2] [--out FILE]

The twin's forecast is re-issued every 24 h from the perturbed truth with 10 % model error;
the error model is the preset's forecast_pod_stationary (stationary KL error modes, AR(1) per
mode); ``*_podekf`` rows use the sample POD of the training errors (forecast_pod) instead.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from navigation import ESTIMATION, SUMMARY, paired_table, reusable, table

ROOT = Path(__file__).resolve().parents[1]
BASE = ["experiment=twin", "scenario.start_random_km=25", "figures=false", "skill.enabled=false", "tracking=none"]
FC = ["flow_model=forecast"]
ORC = ["estimator=oracle"]
SQP = ["planner=sqp"]
FDP = ["planner=dp_forward"]
POD = ["flow_model=forecast_pod"]
TRUTH = ["planner.wind=truth"]  # the planner in the true wind of the test span (its ceiling)
MATRIX = {
    "hold": ["planner=hold"],
    "greedy": ["planner=greedy"],
    "sqp_forecast": SQP + FC,
    "sqp_ekf": SQP,
    "sqp_podekf": SQP + POD,
    "sqp_oracle_est": SQP + ORC,
    "sqp_truth": ["planner=sqp"] + TRUTH,
    "fdp_forecast": FDP + FC,
    "fdp_ekf": FDP,
    "fdp_truth": ["planner=dp_forward"] + TRUTH,
}
PAIRS = [
    ("sqp_ekf", "sqp_forecast"),
    ("sqp_podekf", "sqp_forecast"),
    ("fdp_ekf", "fdp_forecast"),
    ("fdp_ekf", "sqp_ekf"),
    ("fdp_forecast", "sqp_forecast"),
    ("fdp_truth", "sqp_truth"),
]


def run_one(name: str, overrides: list[str], seed: int, out: Path) -> Path:
    run_dir = out / name / f"seed{seed}"
    exe = Path(sys.executable).with_name("romexp")
    cmd = [str(exe), *BASE, f"seed={seed}", f"scenario.start_seed={seed}", f"hydra.run.dir={run_dir}", *overrides]
    if reusable(run_dir, cmd[1:]):  # a finished run of exactly these overrides
        return run_dir
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{name} seed {seed} failed:\n{' '.join(cmd)}\n{proc.stderr[-3000:]}")
    return run_dir


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0,1,2,3,4")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--runs", default=str(ROOT / "outputs" / "bench" / "twin"))
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    seeds = [int(s) for s in args.seeds.split(",")]
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        futs = {pool.submit(run_one, n, o, s, Path(args.runs)): (n, s) for n, o in MATRIX.items() for s in seeds}
        dirs: dict[str, list[Path]] = {n: [] for n in MATRIX}
        for f, (n, _s) in futs.items():
            dirs[n].append(f.result())
    rows = {n: [json.loads((d / "metrics.json").read_text()) for d in ds] for n, ds in dirs.items()}
    seeds_of = {n: [int(d.name[4:]) for d in ds] for n, ds in dirs.items()}
    text = "\n".join(
        [
            f"## Twin navigation (seeds {args.seeds}; mean ± SEM)",
            "",
            table(rows, SUMMARY),
            "",
            "## Estimation",
            "",
            table(rows, ESTIMATION),
            "",
            "## Paired differences (same seed)",
            "",
            paired_table(rows, seeds_of, PAIRS),
        ]
    )
    print(text)
    if args.out:
        Path(args.out).write_text(text + f"\n\nCommand: python benchmarks/twin_navigation.py --seeds {args.seeds}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
