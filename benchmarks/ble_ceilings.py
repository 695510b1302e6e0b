"""Each BLE seed's balloon ceiling, measured by venting (benchmarks/results/ble.md).

BLE draws a balloon per episode; how high it can go (the least pressure venting reaches, 5.6-6.2 kPa)
is the balloon's, not the seed's weather. romexp's simulator has drawn it from BLE's measured
distribution (``PressureRates.ceiling_quantiles``), independently of the seed. This script flies
every seed with "up" at every step in BLE 1.0.1's simulator (``romexp/ble/worker.py``'s pipe) and
records the pressure per step; the ceiling is the least pressure reached (its spread over the last
12 h, as the envelope warms and cools, is printed too). ``--out`` writes the ceilings in the layout
``romexp-ble --starts`` reads (``agents.ceiling.results[seed].initial.ble_ceiling_pa``), so that
``romexp-ble --sim romexp --starts starts.json ceilings.json`` gives each seed BLE's balloon's ceiling:

    .venv/bin/python benchmarks/ble_ceilings.py --seeds 1000-1049 --out benchmarks/results/ble_runs/ceilings.json
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
from pathlib import Path

import numpy as np

from romexp.ble.runner import converse, find_ble_python, parse_seeds

WORKER = Path(__file__).resolve().parents[1] / "romexp" / "ble" / "worker.py"
UP = 2


class AlwaysUp:
    """A controller for ``romexp.ble.runner.converse``: up at every step; keeps each seed's pressures."""

    def __init__(self):
        self.p: dict[int, list[float]] = {}

    def begin(self, env: dict) -> None:
        self.seed = int(env["seed"])
        self.p[self.seed] = []

    def act(self, s: dict) -> int:
        self.p[self.seed].append(float(s["pressure_pa"]))
        return UP


def fly(python: str, seeds: list[int], max_steps: int = 960) -> dict[int, np.ndarray]:
    env = dict(os.environ, TF_CPP_MIN_LOG_LEVEL="3")
    cmd = [python, str(WORKER), "--agent", "pipe", "--seeds", ",".join(map(str, seeds)), "--max-steps", str(max_steps)]
    proc = subprocess.Popen(
        cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=env
    )
    ctrl = AlwaysUp()
    converse(proc, ctrl)
    if proc.wait(60) != 0:
        raise SystemExit(f"BLE worker failed (exit {proc.returncode})")
    return {s: np.asarray(p) for s, p in ctrl.p.items()}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="1000-1049")
    ap.add_argument("--out", default=None, help="write the ceilings for romexp-ble --starts")
    ap.add_argument("--ble-python", default=None)
    a = ap.parse_args(argv)
    seeds = parse_seeds(a.seeds)
    if min(seeds) < 1000:
        raise SystemExit("--seeds: 0-999 are BLE's held-out evaluation seeds; use 1000 and above")
    tracks = fly(find_ble_python(a.ble_python), seeds)
    results = {}
    print("seed  ceiling Pa  last 12 h min / max Pa  steps to reach (+1 Pa)")
    for s, p in tracks.items():
        c = float(p.min())
        tail = p[-240:]
        reach = int(np.argmax(p <= c + 1.0))
        print(f"{s:5d}  {c:9.1f}  {tail.min():9.1f} / {tail.max():7.1f}  {reach:5d}")
        results[str(s)] = {"seed": s, "initial": {"ble_ceiling_pa": c, "ble_ceiling_last12h_max_pa": float(tail.max())}}
    cs = np.array([r["initial"]["ble_ceiling_pa"] for r in results.values()])
    print(
        f"ceilings: {cs.size} seeds, p10 / median / p90 = {np.percentile(cs, 10):.0f} / {np.median(cs):.0f} / "
        f"{np.percentile(cs, 90):.0f} Pa"
    )
    if a.out:
        out = {
            "agents": {"ceiling": {"kind": "always_up", "results": results}},
            "command": "benchmarks/ble_ceilings.py",
        }
        Path(a.out).write_text(json.dumps(out, indent=1))
        print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
