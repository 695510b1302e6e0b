"""Markdown tables of ``romexp-ble`` results: BLE and romexp's own simulator side by side.

    .venv/bin/python benchmarks/ble_tables.py --ble outputs/ble/preset.json outputs/ble/raw.json \
        outputs/ble/baselines.json --own-continuous outputs/ble/own4.json --own outputs/ble/own.json \
        [--anchors ../shared/ble/anchors-1000-1019.json]

Per simulator: TWR50 mean +- SEM per agent over its seeds, the paired differences of the preset
(``romexp``) against every other agent on the seeds both have, and the control time (per act
p50/p95 and per episode). Then the agreement of the two simulators per agent on the seeds both
ran: the paired difference own - BLE, and whether it is within two standard errors; and the
value of estimation (romexp - raw) in each, and their paired difference. ``--own-continuous``: the
runs of romexp's simulator with the truth continuous in altitude (``--truth continuous``), ``--own``
those on the truth files' grid. ``--anchors``: BLE agents' per-seed TWR50 from the
shared harness (identical to ``romexp-ble``'s on every seed both ran; used where the runner has
not run that seed).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from romexp.ble.runner import parse_seeds
from romexp.ble.stats import mean_sem, merge, paired

NAMES = {
    "romexp": "romexp preset (experiment=ble: DP + GP correction)",
    "raw": "the same navigator on the raw forecast (DP, no estimation)",
    "sqp": "SQP MPC on the raw forecast (experiment=ble_sqp, duty cycles)",
    "sqp_truth": "the SQP planning in the true wind (its ceiling)",
    "truth": "the same navigator planning in the true wind (ceiling)",
    "station_seeker": "StationSeeker (BLE)",
    "perciatelli44": "Perciatelli44 (BLE's RL agent)",
    "stay": "stay (floor)",
    "greedy": "greedy level (floor, romexp.agent.simple)",
}


def load(files, anchors=None, seeds=None) -> dict:
    data = merge([json.loads(Path(f).read_text()) for f in files])["agents"]
    out = {k: dict(v["results"]) for k, v in data.items() if v.get("results")}
    if anchors:
        for agent, per_seed in json.loads(Path(anchors).read_text())["twr50"].items():
            res = out.setdefault(agent, {})
            for s, twr in per_seed.items():
                res.setdefault(s, {"twr50": twr, "source": "anchors"})
    if seeds is not None:
        keep = {str(s) for s in seeds}
        out = {k: {s: r for s, r in v.items() if s in keep} for k, v in out.items()}
    return {k: v for k, v in out.items() if v}


def agent_table(res: dict, title: str) -> list[str]:
    lines = [
        f"### {title}",
        "",
        "| agent | n | TWR50 mean ± SEM | act p50 / p95 ms | control s per episode |",
        "|---|---|---|---|---|",
    ]
    for a in sorted(res, key=lambda k: -np.mean([r["twr50"] for r in res[k].values()])):
        r = res[a]
        m, e = mean_sem([v["twr50"] for v in r.values()])
        timed = [v for v in r.values() if "act_p50_ms" in v]
        t = (
            f"{np.median([v['act_p50_ms'] for v in timed]):.1f} / {np.median([v['act_p95_ms'] for v in timed]):.0f} | "
            f"{np.mean([v['controller_s'] for v in timed]):.1f}"
            if timed
            else "- | -"
        )
        lines.append(f"| {NAMES.get(a, a)} | {len(r)} | {m:.3f} ± {e:.3f} | {t} |")
    if "romexp" in res:
        lines += ["", "| paired (same seeds) | n | difference ± SEM | t |", "|---|---|---|---|"]
        for a in res:
            if a == "romexp":
                continue
            m, e, n = paired(res["romexp"], res[a])
            lines.append(f"| romexp preset − {NAMES.get(a, a)} | {n} | {m:+.3f} ± {e:.3f} | {m / e:.1f} |")
    return [*lines, ""]


def agreement(ble: dict, own: dict, title: str = "The two simulators on the same seeds") -> list[str]:
    lines = [
        f"### {title}",
        "",
        "| agent | n | BLE TWR50 | romexp's simulator TWR50 | own − BLE (paired) ± SEM | within 2 SEM |",
        "|---|---|---|---|---|---|",
    ]
    for a in own:
        if a not in ble:
            continue
        common = sorted(set(ble[a]) & set(own[a]), key=int)
        if len(common) < 2:
            continue
        b = mean_sem([ble[a][s]["twr50"] for s in common])
        o = mean_sem([own[a][s]["twr50"] for s in common])
        m, e, n = paired(own[a], ble[a])
        lines.append(
            f"| {NAMES.get(a, a)} | {n} | {b[0]:.3f} ± {b[1]:.3f} | {o[0]:.3f} ± {o[1]:.3f} | {m:+.3f} ± {e:.3f} | "
            f"{'yes' if abs(m) <= 2 * e else 'no'} |"
        )
    lines += ["", "| value of estimation (romexp − raw, paired) | n | difference ± SEM | t |", "|---|---|---|---|"]
    for name, res in (("BLE", ble), ("romexp's simulator", own)):
        if "romexp" in res and "raw" in res:
            common = set(res["romexp"]) & set(res["raw"]) & set(ble.get("romexp", {})) & set(own.get("romexp", {}))
            m, e, n = paired({s: res["romexp"][s] for s in common}, {s: res["raw"][s] for s in common})
            if n >= 2:
                lines.append(f"| {name} (seeds both simulators ran) | {n} | {m:+.3f} ± {e:.3f} | {m / e:.1f} |")
    if all(k in r for r in (ble, own) for k in ("romexp", "raw")):
        common = sorted(set(ble["romexp"]) & set(ble["raw"]) & set(own["romexp"]) & set(own["raw"]), key=int)
        if len(common) >= 2:
            d = [
                (own["romexp"][s]["twr50"] - own["raw"][s]["twr50"])
                - (ble["romexp"][s]["twr50"] - ble["raw"][s]["twr50"])
                for s in common
            ]
            m, e = mean_sem(d)
            lines.append(
                f"| romexp's simulator − BLE (paired per seed) | {len(d)} | {m:+.3f} ± {e:.3f} | {m / e:.1f} |"
            )
    return [*lines, ""]


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ble", nargs="+", required=True)
    ap.add_argument("--own", nargs="*", default=[])
    ap.add_argument("--own-continuous", nargs="*", default=[], help="romexp's simulator with --truth continuous")
    ap.add_argument("--anchors", default=None)
    ap.add_argument("--seeds", default=None, help="only these seeds (A-B or a list, as romexp-ble's)")
    a = ap.parse_args(argv)
    seeds = parse_seeds(a.seeds) if a.seeds else None
    ble = load(a.ble, a.anchors, seeds)
    out = agent_table(ble, "BLE 1.0.1's simulator")
    if a.own_continuous:
        own = load(a.own_continuous, seeds=seeds)
        sim = "romexp's own simulator, the truth continuous in altitude (--sim romexp --truth continuous)"
        out += agent_table(own, sim)
        out += agreement(ble, own, "BLE and romexp's simulator (truth continuous) on the same seeds")
    if a.own:
        own = load(a.own, seeds=seeds)
        out += agent_table(own, "romexp's own simulator, the truth files' grid (romexp-ble --sim romexp)")
        out += agreement(ble, own, "BLE and romexp's simulator (truth files' grid) on the same seeds")
    print("\n".join(out))


if __name__ == "__main__":
    main()
