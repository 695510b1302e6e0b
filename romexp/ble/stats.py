"""Tables of ``romexp-ble`` results: mean +- SEM per agent and paired differences on shared seeds.

SEM = std (ddof 1) / sqrt(n) over the episodes; a paired difference A - B is the mean +- SEM of
the per-seed differences over the seeds both have, with t = mean / SEM.
"""

from __future__ import annotations

import numpy as np


def mean_sem(x) -> tuple[float, float]:
    a = np.asarray(x, float)
    if a.size == 0:
        return float("nan"), float("nan")
    return float(a.mean()), float(a.std(ddof=1) / np.sqrt(a.size)) if a.size > 1 else float("nan")


def paired(a: dict, b: dict, key: str = "twr50") -> tuple[float, float, int]:
    """(mean, SEM, n) of ``a[s][key] - b[s][key]`` over the seeds s both have."""
    common = sorted(set(a) & set(b), key=int)
    d = [a[s][key] - b[s][key] for s in common]
    m, e = mean_sem(d)
    return m, e, len(common)


def merge(files: list[dict]) -> dict:
    """Agents of several result files in one: an agent's seeds are the union over the files (a later
    file's result of the same agent and seed wins)."""
    out: dict = {"agents": {}}
    for f in files:
        for label, ag in f.get("agents", {}).items():
            have = out["agents"].setdefault(label, {**ag, "results": {}})
            have["results"].update(ag.get("results", {}))
    return out


def _act_times(results: list[dict]) -> tuple[float, float, float]:
    p50 = np.median([r["act_p50_ms"] for r in results]) if results and "act_p50_ms" in results[0] else float("nan")
    p95 = np.median([r["act_p95_ms"] for r in results]) if results and "act_p95_ms" in results[0] else float("nan")
    return float(p50), float(p95), float(np.mean([r["controller_s"] for r in results]))


def table(data: dict, seeds=None, first: str | None = None) -> str:
    """The text table of ``data`` (restricted to ``seeds`` when given); pairs ``first`` (default: the
    first agent) against every other agent."""
    agents = {}
    for label, ag in data["agents"].items():
        res = ag["results"]
        if seeds is not None:
            res = {s: r for s, r in res.items() if int(s) in set(seeds)}
        if res:
            agents[label] = res
    if not agents:
        return "no results"
    lines = [
        f"{'agent':<18s} {'n':>3s}  {'TWR50 mean +- SEM':>18s}  {'act p50/p95 ms':>15s}  {'control s/episode':>17s}"
    ]
    for label, res in agents.items():
        m, e = mean_sem([r["twr50"] for r in res.values()])
        p50, p95, ctrl = _act_times(list(res.values()))
        lines.append(f"{label:<18s} {len(res):>3d}  {m:>9.3f} +- {e:<6.3f}  {p50:>6.1f} / {p95:<6.1f}  {ctrl:>17.1f}")
    ref = first if first in agents else next(iter(agents))
    others = [k for k in agents if k != ref]
    if others:
        lines.append("paired differences (same seeds):")
        for o in others:
            m, e, n = paired(agents[ref], agents[o])
            t = m / e if e and np.isfinite(e) and e > 0 else float("nan")
            lines.append(f"  {ref} - {o}: {m:+.3f} +- {e:.3f}  (t = {t:.1f}, n = {n})")
    return "\n".join(lines)
