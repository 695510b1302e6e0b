"""Tables of runs read back from the tracking store (pandas), and markdown rendering.

``runs_frame`` turns MLflow runs into one row per run with columns ``run_id``, ``run_name``,
``status``, the params (config keys, e.g. ``planner.horizon_h``), the metrics and the
``romexp.*`` tags. ``aggregate`` groups rows by config keys and gives mean and std per metric
(``resolve_keys`` maps a config group such as ``planner`` to its tag ``romexp.planner``).
"""

from __future__ import annotations

from typing import Iterable, Sequence

import numpy as np
import pandas as pd

TABLE_METRICS = ("d_f_km", "gamma_bar", "u_rms_mps", "runtime_s", "twr50")


def runs_frame(runs: Iterable) -> pd.DataFrame:
    rows = []
    for r in runs:
        row = {"run_id": r.info.run_id, "run_name": r.info.run_name, "status": r.info.status}
        row.update(r.data.params)
        row.update({k: v for k, v in r.data.metrics.items() if not k.startswith("series.")})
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
        raise KeyError(f"group-by key(s) {missing} are not params of these runs; "
                       f"available: {sorted(c for c in df.columns if '.' in c and not c.startswith('romexp.'))}")
    df = df.copy()
    for k in by:
        df[k] = _as_number(df[k])
    present = [m for m in metrics if m in df.columns]
    g = df.groupby(list(by), sort=True)
    out = g[present].agg(["mean", "std"])
    out.columns = [f"{m}_{s}" for m, s in out.columns]
    out["n_runs"] = g.size()
    return out.reset_index()


def markdown_table(df: pd.DataFrame, by: Sequence[str], metrics: Sequence[str] = TABLE_METRICS,
                   digits: int = 3) -> str:
    """Markdown of an ``aggregate`` frame: 'mean ± std' cells (std omitted for single runs)."""
    present = [m for m in metrics if f"{m}_mean" in df.columns]
    head = list(by) + present + ["n"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for _, row in df.iterrows():
        cells = [f"{row[k]:g}" if isinstance(row[k], (int, float, np.number)) else str(row[k]) for k in by]
        for m in present:
            mu, sd = row[f"{m}_mean"], row[f"{m}_std"]
            cells.append(f"{mu:.{digits}g}" + (f" ± {sd:.2g}" if np.isfinite(sd) and row["n_runs"] > 1 else ""))
        cells.append(str(int(row["n_runs"])))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
