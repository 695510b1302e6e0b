"""Tables of runs read back from the tracking store (pandas), and markdown rendering.

``runs_frame`` turns MLflow runs into one row per run with columns ``run_id``, ``run_name``,
``status``, the params (config keys, e.g. ``planner.horizon_h``), the metrics and the
``romexp.*`` tags. ``aggregate`` groups rows by config keys and gives mean, std (ddof = 1) and
standard error sem = std / sqrt(n) per metric (``resolve_keys`` maps a config group such as
``planner`` to its tag ``romexp.planner``). ``group_metrics`` turns an aggregate into flat
metric names for a sweep's parent run (``twr50_mean/h_6``, ``twr50_sem/h_6``), and
``plot_axes`` picks the x axis and colour of the sweep plot from the swept keys.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence

import numpy as np
import pandas as pd

TABLE_METRICS = ("d_f_km", "gamma_bar", "u_rms_mps", "runtime_s", "twr50")
KEY_METRICS = ("d_f_km", "twr50", "gamma_bar", "u_rms_mps", "j_cl", "runtime_s")
"""The runs table's metric columns (the shared view the tracker stores on the experiment)."""
SERIES_PREFIX = "series/"
"""The closed loop's per-step series are metrics ``series/<name>`` (``series/distance_km``, step =
sampling index). MLflow's run page makes one chart section per key prefix before '/', and puts
named sections before its "Model metrics" (the single values), so the series come first."""


def is_series(key: str) -> bool:
    """A per-step series metric: ``series/<name>``, or ``series.<name>`` as romexp <= 0.2 logged it."""
    return key.startswith((SERIES_PREFIX, "series."))


def runs_frame(runs: Iterable) -> pd.DataFrame:
    rows = []
    for r in runs:
        row = {"run_id": r.info.run_id, "run_name": r.info.run_name, "status": r.info.status}
        row["start_time"] = r.info.start_time
        row.update(r.data.params)
        row.update({k: v for k, v in r.data.metrics.items() if not is_series(k)})
        row.update({k: v for k, v in r.data.tags.items() if k.startswith("romexp.")})
        rows.append(row)
    return pd.DataFrame(rows)


def _as_number(s: pd.Series) -> pd.Series:
    num = pd.to_numeric(s, errors="coerce")
    return num if num.notna().all() else s


def resolve_keys(df: pd.DataFrame, by: Sequence[str]) -> list[str]:
    """Group-by keys as columns of ``df``: a config key (param) as is; a config group
    (``planner``, ``flow_model``, ...; its params are ``planner._target_`` etc.) as its
    component-name tag ``romexp.planner``."""
    return [k if k in df.columns or f"romexp.{k}" not in df.columns else f"romexp.{k}" for k in by]


def aggregate(df: pd.DataFrame, by: Sequence[str], metrics: Sequence[str] = TABLE_METRICS) -> pd.DataFrame:
    """Mean and std over the rows sharing the values of ``by`` (e.g. seeds), one row per group."""
    missing = [k for k in by if k not in df.columns]
    if missing:
        raise KeyError(
            f"group-by key(s) {missing} are not params of these runs; "
            f"available: {sorted(c for c in df.columns if '.' in c and not c.startswith('romexp.'))}"
        )
    df = df.copy()
    for k in by:
        df[k] = _as_number(df[k])
    present = [m for m in metrics if m in df.columns]
    g = df.groupby(list(by), sort=True)
    out = g[present].agg(["mean", "std", "count"])
    for m in present:
        out[(m, "sem")] = out[(m, "std")] / np.sqrt(out[(m, "count")])
    out = out[[(m, s) for m in present for s in ("mean", "std", "sem")]]
    out.columns = [f"{m}_{s}" for m, s in out.columns]
    out["n_runs"] = g.size()
    return out.reset_index()


def _is_numeric(s: pd.Series) -> bool:
    return bool(len(s)) and pd.to_numeric(s, errors="coerce").notna().all()


def group_label(row, keys: Sequence[str], short: dict[str, str]) -> str:
    """'h_6', 'planner_rti h_6': a group's values under the keys' short names, in the characters
    MLflow allows in metric names on every platform (letters, digits, _ - . / and space)."""
    parts = []
    for k in keys:
        v = row[k]
        v = f"{v:g}" if isinstance(v, (int, float, np.number)) else str(v)
        parts.append(f"{short.get(k, k)}_{v}")
    return re.sub(r"[^\w.\- /]", "_", " ".join(parts))


def group_metrics(
    agg: pd.DataFrame, keys: Sequence[str], short: dict[str, str], metrics: Sequence[str] = TABLE_METRICS
) -> dict[str, float]:
    """{'<metric>_mean/<group>': mean, '<metric>_sem/<group>': sem} for every group of an aggregate
    (the sem of a single-run group is NaN and so not logged)."""
    out = {}
    for _, row in agg.iterrows():
        label = group_label(row, keys, short)
        for m in metrics:
            for stat in ("mean", "sem"):
                col = f"{m}_{stat}"
                if col in agg.columns and np.isfinite(row[col]):
                    out[f"{m}_{stat}/{label}"] = float(row[col])
    return out


def plot_axes(df: pd.DataFrame, keys: Sequence[str], swept: Sequence[str]) -> tuple[str, str | None]:
    """(x, hue) of the sweep plot: the first numeric group key on x (a trend), a categorical one
    (or the second numeric one) as the colour; else the first category on x (points, not a
    line) and the second as the colour. The seed is never x while anything else varies (the
    seeds are the replicates each point averages); a sweep over seeds only plots against the
    seed, as categories."""
    keys = [k for k in keys if k in df.columns and k != "seed"]
    varying = [k for k in keys if df[k].nunique() > 1]
    numeric = [k for k in varying if _is_numeric(df[k])]
    cats = [k for k in varying if k not in numeric]
    if numeric:
        rest = cats + numeric[1:]
        return numeric[0], (rest[0] if rest else None)
    if cats:
        return cats[0], (cats[1] if len(cats) > 1 else None)
    if "seed" in swept and "seed" in df.columns:
        return "seed", None
    return (keys[0] if keys else "run_name"), None


def markdown_table(
    df: pd.DataFrame, by: Sequence[str], metrics: Sequence[str] = TABLE_METRICS, digits: int = 3, stat: str = "std"
) -> str:
    """Markdown of an ``aggregate`` frame: 'mean ± std' (or 'mean ± sem', the standard error of
    the mean, with ``stat="sem"``) cells; the spread is omitted for single runs."""
    if stat not in ("std", "sem"):
        raise ValueError(f"stat={stat!r}: 'std' or 'sem'")
    present = [m for m in metrics if f"{m}_mean" in df.columns]
    head = list(by) + present + ["n"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for _, row in df.iterrows():
        cells = [f"{row[k]:g}" if isinstance(row[k], (int, float, np.number)) else str(row[k]) for k in by]
        for m in present:
            mu, sd = row[f"{m}_mean"], row[f"{m}_{stat}"]
            cells.append(f"{mu:.{digits}g}" + (f" ± {sd:.2g}" if np.isfinite(sd) and row["n_runs"] > 1 else ""))
        cells.append(str(int(row["n_runs"])))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
