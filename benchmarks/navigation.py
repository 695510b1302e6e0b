"""Navigation benchmark on the strato set (experiment=strato_48h): planner x estimator matrix.

Runs each configuration once per episode with the ``romexp`` console script (tracking=none, one
run directory each, ``--jobs`` at a time), reads the runs' metrics.json / trajectory.nc and prints
markdown tables of mean +- standard error over the episodes (SEM = sample std / sqrt(n)).

    python benchmarks/navigation.py                      # the final matrix, test episodes 10-19
    python benchmarks/navigation.py --validate           # leave-one-episode-out on episodes 0-9
    python benchmarks/navigation.py --only dp_ekf,sqp_ekf --out benchmarks/results/strato_48h.md

Episode k runs with seed k (its start offset and sensor noise), the same for every configuration;
``--starts S`` adds S - 1 more start offsets per episode (seeds k + 1000 j), whose metrics are averaged
per episode before the statistics (the episode stays the unit of the standard error).
--validate: fold k trains on episodes {0..9} minus k and tests on k (never on 10-19); the
validation configurations are VALIDATION below. A finished run of the same overrides (its
metrics.json and .hydra/overrides.yaml) is reused (``--fresh`` to rerun).
Needs the strato data: $ROMEXP_STRATO_DIR or ../shared/data/strato.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from romexp.tracking import paired

ROOT = Path(__file__).resolve().parents[1]
TEST_EPISODES = list(range(10, 20))
TRAIN_EPISODES = list(range(10))

FC = ["flow_model=forecast"]
EKF = []  # the preset's: forecast_pod_stationary + ekf
GP = ["estimator=gp"]
ORC = ["estimator=oracle"]
OLD = ["flow_model=forecast_pod"]  # sample-POD error modes (before the fix)
SQP = ["planner=sqp", "planner.horizon_h=6"]
FDP = []  # the preset's planner: dp_forward (12 h, quadratic)
BDP = ["experiment=dp12_twr"]  # the backward (semi-Lagrangian) DP with the settings validated for it
TRUTH = ["planner.wind=truth"]  # the planner in the true wind of the test span (its ceiling)
MATRIX = {  # in run order: the baselines and sqp first, then the forward DP, then the backward DP
    "hold": ["planner=hold"],
    "greedy": ["planner=greedy"],
    "sqp_forecast": SQP + FC,
    "sqp_ekf": SQP + EKF,
    "sqp_gp": SQP + GP,
    "sqp_oracle_est": SQP + ORC,
    "sqp_truth": ["planner=sqp"] + TRUTH,  # SQP (6 h) in the true wind
    "sqpdpf_ekf": ["experiment=sqp_dp_forward", "planner.horizon_h=6"],  # SQP started from the forward DP
    "fdp_forecast": FDP + FC,
    "fdp_ekf": FDP + EKF,
    "fdp_gp": FDP + GP,
    "fdp_oracle_est": FDP + ORC,
    "fdp_truth": ["planner=dp_forward"] + TRUTH,  # the forward DP in the true wind
    "dp_ekf": BDP + EKF,
    "dp_truth": BDP + TRUTH,
}
X3 = ["data.error_scale=3"]  # sensitivity: the archived forecast error tripled (about 3 m/s rms), train and test
MATRIX.update(
    {
        "sqp_forecast_x3": SQP + FC + X3,
        "sqp_ekf_x3": SQP + EKF + X3,
        "sqp_gp_x3": SQP + GP + X3,
        "sqp_truth_x3": ["planner=sqp"] + TRUTH + X3,
        "fdp_forecast_x3": FDP + FC + X3,
        "fdp_ekf_x3": FDP + EKF + X3,
        "fdp_truth_x3": ["planner=dp_forward"] + TRUTH + X3,
    }
)
# 25 fixed sensors besides the agent: 5 soundings (the station and 150 km N, S, E, W of it) x 5 levels
_COLUMNS = ((0, 0), (150, 0), (-150, 0), (0, 150), (0, -150))
SONDES = [
    "scenario.sensors_km=["
    + ",".join(f"[{x},{y},{z}]" for x, y in _COLUMNS for z in (15.5, 16.5, 17.5, 18.5, 19.5))
    + "]"
]
HOLD = ["planner=hold"]  # estimation only: cheap runs along a held-altitude path
VALIDATION = {
    "hold_forecast": HOLD + FC,
    "hold_podekf": HOLD + OLD,
    "hold_ekf30": HOLD + ["flow_model.error_model.n_modes=30"],
    "hold_ekf60": HOLD,
    "hold_ekf120": HOLD + ["flow_model.error_model.n_modes=120"],
    "hold_gp": HOLD + GP,
    "dp6q_forecast": BDP + ["planner.horizon_h=6", "planner/cost=quadratic"] + FC,
    "dp6q_podekf": BDP + ["planner.horizon_h=6", "planner/cost=quadratic"] + OLD,
    "dp6q_ekf": BDP + ["planner.horizon_h=6", "planner/cost=quadratic"],
    "dp6q_gp": BDP + ["planner.horizon_h=6", "planner/cost=quadratic"] + GP,
    "dp12t_ekf": BDP + ["planner.horizon_h=12", "planner/cost=twr"],
    "dp24t_ekf": BDP + ["planner.horizon_h=24", "planner/cost=twr"],
    "sqp6_ekf": SQP,
    "sqp6_forecast": SQP + FC,
    "sqp_truth": ["planner=sqp"] + TRUTH,
    "dp_truth": BDP + TRUTH,
    "fdp_truth": ["planner=dp_forward"] + TRUTH,
    "fdp10_truth": ["planner=dp_forward"] + TRUTH + ["planner.cell_km=10"],
    "fdp10_ekf": ["planner=dp_forward", "planner.cell_km=10"],
    "fdp_ekf_q": ["planner=dp_forward"],
    "fdp_forecast_q": ["planner=dp_forward"] + FC,
    "sqp6_ekf_sondes": SQP + SONDES,
    "sqp6_forecast_sondes": SQP + FC + SONDES,
    "fdp6_ekf": ["planner=dp_forward", "planner.horizon_h=6"],
    "sqpfdp_ekf": ["experiment=sqp_dp_forward", "planner.horizon_h=6"],
    "fdpr2_ekf": ["planner=dp_forward", "planner.refine=2"],
    "fdp10q12_truth": ["planner=dp_forward"] + TRUTH,
    "fdp24_truth": ["planner=dp_forward"] + TRUTH + ["planner.horizon_h=24"],
    "fdp24_ekf": ["planner=dp_forward", "planner.horizon_h=24"],
    "fdp10q6_truth": ["planner=dp_forward"] + TRUTH + ["planner.horizon_h=6"],
    "fdp_ekf": ["planner=dp_forward"],
    "fdp_forecast": ["planner=dp_forward"] + FC,
}
PAIRS = [
    ("sqp_ekf", "sqp_forecast"),
    ("sqp_gp", "sqp_forecast"),
    ("sqp_oracle_est", "sqp_forecast"),
    ("fdp_ekf", "fdp_forecast"),
    ("fdp_gp", "fdp_forecast"),
    ("fdp_oracle_est", "fdp_forecast"),
    ("fdp_forecast", "sqp_forecast"),
    ("fdp_ekf", "sqp_ekf"),
    ("fdp_gp", "sqp_gp"),
    ("fdp_oracle_est", "sqp_oracle_est"),
    ("fdp_truth", "sqp_truth"),
    ("sqpdpf_ekf", "sqp_ekf"),
    ("dp_ekf", "sqp_ekf"),
    ("sqp_ekf_x3", "sqp_forecast_x3"),
    ("sqp_gp_x3", "sqp_forecast_x3"),
    ("fdp_ekf_x3", "fdp_forecast_x3"),
    ("fdp_forecast_x3", "sqp_forecast_x3"),
    ("fdp_ekf_x3", "sqp_ekf_x3"),
    ("fdp_truth_x3", "sqp_truth_x3"),
    ("dp_truth", "sqp_truth"),
    ("fdp_ekf", "dp_ekf"),
    ("hold_ekf60", "hold_forecast"),
    ("hold_ekf120", "hold_forecast"),
    ("hold_gp", "hold_forecast"),
    ("hold_podekf", "hold_forecast"),
    ("fdp_ekf_q", "sqp6_ekf"),
    ("fdp_forecast_q", "sqp6_forecast"),
    ("fdp_ekf_q", "fdp_forecast_q"),
    ("sqp6_ekf", "sqp6_forecast"),
    ("sqpfdp_ekf", "sqp6_ekf"),
    ("fdp10q12_truth", "sqp_truth"),
    ("sqp6_ekf_sondes", "sqp6_forecast_sondes"),
]
# the tables' columns and statistics are the package's (romexp.tracking.paired), so that
# `romexp-report --paired` prints the same tables from the tracking store
SUMMARY, ESTIMATION = paired.SUMMARY, paired.ESTIMATION


def reusable(run_dir: Path, overrides: list[str]) -> bool:
    """A finished run (metrics.json) of exactly these overrides (its .hydra/overrides.yaml; hydra.*
    keys aside): a directory left by another configuration of the same name is rerun, not reused."""
    import yaml

    done, recorded = run_dir / "metrics.json", run_dir / ".hydra" / "overrides.yaml"
    if not (done.exists() and recorded.exists()):
        return False
    return yaml.safe_load(recorded.read_text()) == [o for o in overrides if not o.startswith("hydra.")]


def run_one(
    name: str, overrides: list[str], episode: int, train: list[int], out: Path, fresh: bool, start: int = 0
) -> Path:
    """One run; start j > 0 is another start offset of the episode (seed episode + 1000 j)."""
    run_dir = out / name / (f"ep{episode:02d}" + (f"s{start}" if start else ""))
    exe = Path(sys.executable).with_name("romexp")
    # a configuration's own experiment presets (experiment=dp12_twr) join the strato preset's list
    presets = ["strato_48h"] + [o.split("=", 1)[1] for o in overrides if o.startswith("experiment=")]
    overrides = [o for o in overrides if not o.startswith("experiment=")]
    cmd = [
        str(exe) if exe.exists() else "romexp",
        f"experiment=[{','.join(presets)}]" if len(presets) > 1 else "experiment=strato_48h",
        f"data.test_episode={episode}",
        f"data.train_episodes=[{','.join(map(str, train))}]",
        f"seed={episode + 1000 * start}",
        "tracking=none",
        f"hydra.run.dir={run_dir}",
        *overrides,
    ]
    if not fresh and reusable(run_dir, cmd[1:]):
        return run_dir
    env = dict(os.environ)
    env.setdefault("ROMEXP_STRATO_DIR", str((ROOT / ".." / "shared" / "data" / "strato").resolve()))
    proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{name} episode {episode} failed:\n{' '.join(cmd)}\n{proc.stderr[-3000:]}")
    return run_dir


mean_sem, table = paired.mean_sem, paired.table


def paired_table(rows: dict[str, list[dict]], episodes: dict[str, list[int]], pairs=None) -> str:
    """Per-episode differences a - b (same episode, same seed), mean +- SEM, for the PAIRS present."""
    return paired.paired_table(rows, episodes, PAIRS if pairs is None else pairs)


def rmse_time_table(dirs: dict[str, list[Path]], bin_h: float = 1.0, every: int = 4) -> str:
    """Field RMSE per hourly bin, mean over episodes (every ``every``-th bin shown)."""
    import xarray as xr

    from romexp.metrics.estimation import rmse_vs_time

    curves = {}
    for name, ds in dirs.items():
        per = []
        for d in ds:
            with xr.open_dataset(d / "trajectory.nc") as tr:
                res = SimpleNamespace(
                    t=tr["t_state"].values,
                    u=tr["u_z"].values,
                    field_rmse=tr["field_rmse"].values,
                    v_pred=np.column_stack([tr["wind_pred_u"].values, tr["wind_pred_v"].values]),
                    v_true=np.column_stack([tr["wind_true_u"].values, tr["wind_true_v"].values]),
                )
            per.append(rmse_vs_time(res, bin_h)["field_rmse_mps"].to_numpy())
        n = min(p.size for p in per)
        curves[name] = np.mean([p[:n] for p in per], axis=0)
    n = min(c.size for c in curves.values())
    hours = list(range(0, n, every))
    lines = ["| t (h) | " + " | ".join(curves) + " |", "|" + "---|" * (len(curves) + 1)]
    for h in hours:
        lines.append(f"| {h * bin_h:g} | " + " | ".join(f"{c[h]:.3f}" for c in curves.values()) + " |")
    return "\n".join(lines)


def per_episode(dirs: dict[str, list[Path]]) -> tuple[dict[str, list[dict]], dict[str, list[int]]]:
    """Each configuration's metrics per episode (numeric ones averaged over the episode's starts)
    and the episodes, in order: the episode is the unit of the standard errors."""
    rows, episodes = {}, {}
    for n, ds in dirs.items():
        by: dict[int, list[dict]] = {}
        for d in ds:
            by.setdefault(int(d.name[2:4]), []).append(json.loads((d / "metrics.json").read_text()))
        episodes[n] = sorted(by)
        rows[n] = [
            {k: float(np.mean([m[k] for m in by[e]])) for k, v in by[e][0].items() if isinstance(v, (int, float))}
            for e in episodes[n]
        ]
    return rows, episodes


def span(eps: list[int]) -> str:
    """[10, 11, ..., 19] -> '10-19' (a contiguous run), else the list."""
    return f"{eps[0]}-{eps[-1]}" if eps == list(range(eps[0], eps[-1] + 1)) else ",".join(map(str, eps))


def parse_episodes(
    spec: str, lowest: int = 10, why: str = "episodes 0-9 are the training episodes; test on 10 and above"
) -> list[int]:
    """'20-59' or '20,21,30-39' -> episode numbers; any below ``lowest`` is refused, saying ``why``."""
    out: list[int] = []
    for part in spec.split(","):
        a, _, b = part.partition("-")
        out.extend(range(int(a), int(b or a) + 1))
    if min(out) < lowest:
        raise SystemExit(f"--episodes {spec}: {why}")
    if max(out) > 99:
        raise SystemExit(f"--episodes {spec}: run directories hold two-digit episode numbers; use 10-99")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--validate", action="store_true", help="leave-one-episode-out on episodes 0-9")
    ap.add_argument("--folds", default=None, help="validation folds (held-out training episodes), e.g. 0,2,4")
    ap.add_argument("--only", default=None, help="comma-separated configuration names")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--runs", default=str(ROOT / "outputs" / "bench" / "navigation"))
    ap.add_argument("--fresh", action="store_true")
    ap.add_argument(
        "--starts", type=int, default=1, help="start offsets per episode (seeds k, k + 1000, ...), averaged per episode"
    )
    ap.add_argument("--out", default=None, help="also write the tables to this markdown file")
    ap.add_argument(
        "--episodes",
        default=None,
        help="test episodes instead of 10-19, e.g. 20-59 (episodes made by benchmarks/strato_episodes.py "
        "in $ROMEXP_STRATO_DIR beside the shared ones); training stays 0-9",
    )
    args = ap.parse_args(argv)
    test_episodes = parse_episodes(args.episodes) if args.episodes else TEST_EPISODES
    configs = VALIDATION if args.validate else MATRIX
    if args.only:
        configs = {k: configs[k] for k in args.only.split(",")}
    if args.validate:
        folds = [int(f) for f in args.folds.split(",")] if args.folds else TRAIN_EPISODES
        jobs = [(n, o, k, [e for e in TRAIN_EPISODES if e != k]) for n, o in configs.items() for k in folds]
        out = Path(args.runs) / "validation"
    else:
        jobs = [(n, o, k, TRAIN_EPISODES) for n, o in configs.items() for k in test_episodes]
        out = Path(args.runs) / "test"
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        futs = {
            pool.submit(run_one, n, o, k, tr, out, args.fresh, j): (n, k)
            for n, o, k, tr in jobs
            for j in range(args.starts)
        }
        dirs: dict[str, list[Path]] = {n: [] for n in configs}
        for f, (n, _k) in futs.items():
            dirs[n].append(f.result())
    rows, episodes = per_episode(dirs)
    eps = "validation folds " + ",".join(map(str, folds)) if args.validate else f"test episodes {span(test_episodes)}"
    if args.starts > 1:
        eps += f", {args.starts} starts per episode averaged"
    text = [
        f"## Navigation ({eps}; mean ± SEM over episodes)",
        "",
        table(rows, SUMMARY),
        "",
        "## Estimation",
        "",
        table(rows, ESTIMATION),
        "",
        "## Paired differences (per episode, same seed; mean ± SEM)",
        "",
        paired_table(rows, episodes),
    ]
    est = {k: v for k, v in dirs.items() if k in ("fdp_forecast", "fdp_ekf", "fdp_gp", "fdp_oracle_est")} or {
        k: v for k, v in dirs.items() if k.startswith("hold_")
    }
    if est:
        text += ["", "## Field RMSE vs time (m/s, hourly bins, mean over episodes)", "", rmse_time_table(est)]
    out_text = "\n".join(text)
    print(out_text)
    if args.out:
        Path(args.out).write_text(out_text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
