"""Benchmark statistics over paired units: mean ± SEM per group and paired differences.

A benchmark matrix runs every configuration (group) on the same units (episodes, each with its
own seed), so two configurations are compared by the differences on each unit, whose standard
error is much smaller than the two groups' own. ``rows`` is ``{group: [metrics of unit 1, ...]}``
(a unit's metrics averaged over its runs first, e.g. several start offsets: the unit stays the
unit of the standard error) and ``units`` ``{group: [unit, ...]}`` in the same order.

- ``table(rows, cols)``: one line per group, 'mean ± SEM' per metric (SEM = sample std (ddof 1)
  / sqrt(n); 'nan' for a single unit), fixed decimals per column;
- ``paired_table(rows, units, pairs)``: per pair (a, b), the mean ± SEM of a - b over the units both
  have.

``benchmarks/navigation.py`` (from run directories) and ``romexp-report --paired`` (from the
tracking store, ``rows_from_frame``) print the same tables from the same numbers.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

Column = tuple[str, str, int]  # (metric, header, decimals)

SUMMARY: list[Column] = [
    ("twr50", "TWR50", 3),
    ("mean_dist_km", "mean dist (km)", 1),
    ("climb_h", "climb (h)", 1),
    ("sink_h", "sink (h)", 1),
]
ESTIMATION: list[Column] = [
    ("field_rmse_mps", "field RMSE (m/s)", 3),
    ("path_wind_rmse_mps", "path wind RMSE (m/s)", 3),
]
PAIRED: list[Column] = [
    ("twr50", "TWR50", 3),
    ("field_rmse_mps", "field RMSE", 3),
    ("path_wind_rmse_mps", "path RMSE", 3),
]


def mean_sem(x) -> tuple[float, float]:
    x = np.asarray(x, float)
    return float(x.mean()), float(x.std(ddof=1) / np.sqrt(x.size)) if x.size > 1 else float("nan")


def table(rows: dict[str, list[dict]], cols: Sequence[Column]) -> str:
    head = "| config | n | " + " | ".join(c[1] for c in cols) + " |"
    lines = [head, "|" + "---|" * (len(cols) + 2)]
    for name, ms in rows.items():
        cells = []
        for key, _, nd in cols:
            m, s = mean_sem([r[key] for r in ms])
            cells.append(f"{m:.{nd}f} ± {s:.{nd}f}")
        lines.append(f"| {name} | {len(ms)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def paired_table(
    rows: dict[str, list[dict]],
    units: dict[str, list],
    pairs: Sequence[tuple[str, str]],
    keys: Sequence[Column] = PAIRED,
) -> str:
    """Per-unit differences a - b (same unit, same seed), mean ± SEM, for the pairs present."""
    lines = ["| a - b | n | " + " | ".join(k[1] for k in keys) + " |", "|" + "---|" * (len(keys) + 2)]
    for a, b in pairs:
        if a not in rows or b not in rows:
            continue
        common = sorted(set(units[a]) & set(units[b]))
        ra = dict(zip(units[a], rows[a]))
        rb = dict(zip(units[b], rows[b]))
        cells = []
        for key, _, nd in keys:
            m, s = mean_sem([ra[e][key] - rb[e][key] for e in common])
            cells.append(f"{m:+.{nd}f} ± {s:.{nd}f}")
        lines.append(f"| {a} - {b} | {len(common)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _label(v) -> str:
    if isinstance(v, (float, np.floating)) and float(v).is_integer():
        return str(int(v))
    return str(v)


def rows_from_frame(
    df: pd.DataFrame, by: str, unit: str, metrics: Sequence[str], groups: Sequence[str] | None = None
) -> tuple[dict[str, list[dict]], dict[str, list]]:
    """(rows, units) of a runs table (``romexp.tracking.summary.runs_frame``): the runs grouped by
    the values of ``by``, each group's metrics averaged per value of ``unit`` (runs of one unit, e.g.
    several starts of an episode); units sorted; groups in the order ``groups`` when given, else in
    the order of their first run (``start_time`` when present, else the frame's)."""
    for k in (by, unit):
        if k not in df.columns:
            raise KeyError(f"{k!r} is not a param or tag of these runs; available: {sorted(df.columns)}")
    present = [m for m in metrics if m in df.columns]
    d = df.copy()
    d[unit] = pd.to_numeric(d[unit], errors="coerce").where(lambda s: s.notna(), d[unit])
    d["_group"] = d[by].map(_label)
    if groups is None:
        order = d.sort_values("start_time", kind="stable") if "start_time" in d.columns else d
        groups = list(dict.fromkeys(order["_group"]))
    rows: dict[str, list[dict]] = {}
    units: dict[str, list] = {}
    for g in groups:
        sub = d[d["_group"] == str(g)]
        if sub.empty:
            continue
        us = sorted(sub[unit].unique())
        units[str(g)] = [int(u) if isinstance(u, (float, np.floating)) and float(u).is_integer() else u for u in us]
        rows[str(g)] = [
            {m: float(np.mean(sub.loc[sub[unit] == u, m].astype(float).to_numpy())) for m in present} for u in us
        ]
    return rows, units
