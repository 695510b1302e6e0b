"""Control time of the BLE navigator (``experiment=ble``): per act (p50, p95) and per 48-h episode.

Flies the preset's ``PressureNavigator`` in romexp's own pressure-balloon simulator
(``romexp.sim.pressure_balloon``) on strato episodes, so it needs neither BLE nor its venv; the
navigator's work is the same as in BLE (one reset, an act every 3 min, a horizon DP every
``replan_min``). Prints one row per episode and the medians; never asserts a time.

    .venv/bin/python benchmarks/navigator_timing.py [--episodes 0-2] [--data DIR] [overrides ...]
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

from romexp.ble.controller import NavigatorController
from romexp.ble.runner import build_navigator, navigator_config, parse_seeds
from romexp.sim import pressure_balloon as pb
from romexp.threads import single_thread_blas

REPO = Path(__file__).resolve().parents[1]


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("overrides", nargs="*", default=["experiment=ble"])
    ap.add_argument("--episodes", default="0-2", help="strato episode numbers (by date)")
    ap.add_argument("--data", default=os.environ.get("ROMEXP_STRATO_DIR", str(REPO.parent / "shared/data/strato")))
    a = ap.parse_args(argv)
    if not Path(a.data).is_dir():
        raise SystemExit(f"--data={a.data!r}: no strato folder (set ROMEXP_STRATO_DIR or --data)")
    cfg = navigator_config(a.overrides or ["experiment=ble"])
    head = ("episode", "reset s", "replans", "act p50 ms", "act p95 ms", "episode s", "TWR50")
    print(" ".join(f"{h:>10s}" for h in head))
    rows = []
    with single_thread_blas():
        for k in parse_seeds(a.episodes):
            ep = pb.strato_episode(a.data, k)
            ctrl = NavigatorController(build_navigator(cfg))
            start = pb.ble_like_start(np.random.default_rng(1000 + k))
            tic = time.process_time()
            r = pb.run_episode(ctrl, ep, start, 5900.0, seed=1000 + k)
            cpu = time.process_time() - tic
            st = r["controller_stats"]
            rows.append((st["reset_s"], st["nav_act_p50_ms"], st["nav_act_p95_ms"], st["nav_total_s"]))
            cells = (k, st["reset_s"], st["replans"], st["nav_act_p50_ms"], st["nav_act_p95_ms"], st["nav_total_s"])
            print(" ".join(f"{c:>10.2f}" if isinstance(c, float) else f"{c:>10d}" for c in cells), end=" ")
            print(f"{r['twr50']:>10.3f}   (process CPU {cpu:.1f} s)")
    m = np.median(np.array(rows), axis=0)
    print(f"median: reset {m[0]:.2f} s, act p50 {m[1]:.2f} ms, act p95 {m[2]:.1f} ms, control per episode {m[3]:.1f} s")


if __name__ == "__main__":
    main()
