"""How far BLE's balloon strays from romexp's actuator model, step by step (benchmarks/results/ble.md).

Flies a fixed schedule (24 steps each of up, stay, down, stay, repeated) in BLE 1.0.1's simulator
through ``romexp/ble/worker.py``'s pipe and records every 3-min step's pressure change. It prints
the change at "stay" (romexp's simulator holds the pressure exactly) and, for up and down, the
ratio of BLE's rate to ``romexp.sim.sun.PressureRates`` (BLE's medians by pressure x sun, what both
the navigator and romexp's simulator use) at the step's pressure and sun elevation, overall and per
seed, and how well one pump step's ratio predicts a later one (the navigator's
``pump_memory_h``). Seeds 1050 and above (not those of the tables); needs BLE's venv (``make ble-setup``):

    .venv/bin/python benchmarks/ble_rates_spread.py --seeds 1050-1069 [--ble-python .ble-venv/bin/python]
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import subprocess
from pathlib import Path

import numpy as np

from romexp.ble.runner import converse, find_ble_python, parse_seeds
from romexp.sim.sun import PressureRates, solar_elevation_deg, unix_seconds

WORKER = Path(__file__).resolve().parents[1] / "romexp" / "ble" / "worker.py"
SCHEDULE = (2, 1, 0, 1)  # up, stay, down, stay: 24 steps each
BLOCK = 24


class Schedule:
    """A controller for ``romexp.ble.runner.converse``: the fixed schedule; keeps a row (seed, action,
    p before, p after, sun elevation deg) per step."""

    def __init__(self):
        self.rows: list[list[float]] = []

    def begin(self, env: dict) -> None:
        self.where, self.prev = (env["lat_deg"], env["lon_deg"], env["seed"]), None

    def act(self, s: dict) -> int:
        if self.prev is not None:
            when = unix_seconds(dt.datetime.fromisoformat(self.prev["date_time"]))
            el = float(solar_elevation_deg(self.where[0], self.where[1], when))
            self.rows.append([self.where[2], self.prev["a"], self.prev["pressure_pa"], s["pressure_pa"], el])
        a = SCHEDULE[(s["step"] // BLOCK) % len(SCHEDULE)]
        self.prev = {**s, "a": a}
        return a


def fly(python: str, seeds: list[int]) -> np.ndarray:
    """Rows (seed, action, p before, p after, sun elevation deg) of every step."""
    env = dict(os.environ, TF_CPP_MIN_LOG_LEVEL="3")
    cmd = [python, str(WORKER), "--agent", "pipe", "--seeds", ",".join(map(str, seeds))]
    proc = subprocess.Popen(
        cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=env
    )
    ctrl = Schedule()
    converse(proc, ctrl)
    proc.wait(60)
    return np.array(ctrl.rows)


def report(rows: np.ndarray, p_max_pa: float = 11_300.0) -> str:
    seed, act, p0, p1, el = rows.T
    rates = PressureRates()
    out = []
    stay = (act == 1) & (p0 < p_max_pa)
    d = p1[stay] - p0[stay]
    q = np.percentile(d, [10, 50, 90])
    out.append(
        f"stay: {stay.sum()} steps, pressure change per step p10 / median / p90 = "
        f"{q[0]:+.2f} / {q[1]:+.2f} / {q[2]:+.2f} Pa"
    )
    for a, name in ((0, "down (pump)"), (2, "up (vent)")):
        m = (act == a) & (p0 < p_max_pa) & (p0 > 6200.0)  # off the ceiling and the floor
        model = np.array(
            [rates.rates(np.array([p]), e)[0 if a == 2 else 1][0] for p, e in zip(p0[m], el[m], strict=True)]
        )
        got = (p1[m] - p0[m]) / 180.0 * (1.0 if a == 0 else -1.0)
        r = got / model
        q = np.percentile(r, [10, 25, 50, 75, 90])
        per = [np.median(r[seed[m] == s]) for s in np.unique(seed[m])]
        out.append(
            f"{name}: {m.sum()} steps, BLE rate / romexp's model p10 {q[0]:.2f}  p25 {q[1]:.2f}  median {q[2]:.2f}  "
            f"p75 {q[3]:.2f}  p90 {q[4]:.2f}; per-seed medians {min(per):.2f}-{max(per):.2f}"
        )
        if a == 0:
            out.append(persistence(seed[m], np.flatnonzero(m), r))
    return "\n".join(out)


def persistence(seed: np.ndarray, step: np.ndarray, ratio: np.ndarray, gaps_h=(0.05, 0.5, 1.0)) -> str:
    """How well a pump step's measured ratio predicts a later one of the same seed (median |log ratio
    difference| at about each gap, +-25 %), against the table's (|log ratio|): what sets
    ``PressureNavigator(pump_memory_h=)``. Ratios clipped at 0.05 (a blocked pump)."""
    lr = np.log(np.clip(ratio, 0.05, None))
    parts = [f"the table's {np.median(np.abs(lr)):.3f}"]
    for g in gaps_h:
        n = g * 3600.0 / 180.0
        d = []
        for s in np.unique(seed):
            k = np.flatnonzero(seed == s)
            for i in k:
                j = k[(step[k] > step[i] + 0.75 * n) & (step[k] <= step[i] + 1.25 * n)]
                d.extend(lr[j] - lr[i])
        parts.append(f"{g:g} h later {np.median(np.abs(d)):.3f}" if d else f"{g:g} h later -")
    return "  pump ratio predicted by a measured one, median |log difference|: " + ", ".join(parts)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="1050-1069")
    ap.add_argument("--ble-python", default=None)
    a = ap.parse_args(argv)
    seeds = parse_seeds(a.seeds)
    if min(seeds) < 1000:
        raise SystemExit("--seeds: 0-999 are BLE's held-out evaluation seeds; use 1000 and above")
    print(report(fly(find_ble_python(a.ble_python), seeds)))


if __name__ == "__main__":
    main()
