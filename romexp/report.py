"""``romexp-report``: the paper's Table I from the runs in a tracking store.

    romexp-report [--experiment NAME] [--uri sqlite:///.../mlflow.db | http://host:5000]
                  [--by planner.horizon_h ...] [--sweep latest|all|RUN_ID] [--filter MLFLOW_FILTER]
                  [--metrics ...] [--stat std|sem] [--out table.csv]
                  [--paired A,B [--paired C,D ...] [--unit data.test_episode] [--groups A,B,C]]

Reads the finished runs (by default the child runs of the latest sweep, in the experiment
that holds it unless ``--experiment`` names one; all runs with ``--sweep all``) into pandas,
groups them by the given config keys and prints mean ± std (``--stat sem``: ± the standard
error of the mean, for results over episodes) of d_f (km), gamma_bar, u_rms (m/s), RT (s) and
TWR50 as markdown; writes CSV.
``--uri`` takes any MLflow tracking URI: the embedded store (default ``$MLFLOW_TRACKING_URI``,
else ``sqlite:///<$ROMEXP_OUTPUT_DIR or cwd/outputs>/mlflow.db``) or a server, ``--uri http://host:5000``.
A config group given to ``--by`` (``--by planner``) groups by its component name.
``--paired A,B`` (a benchmark matrix, ``romexp -m +benchmark=strato_matrix``): the groups of the one
``--by`` key (``benchmark.config``) over the units ``--unit`` (default ``data.test_episode``, else
``seed``; a unit's runs averaged first), mean ± SEM per group and the paired differences A - B per
unit, the tables of ``benchmarks/navigation.py`` (``romexp.tracking.paired``).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from romexp.tracking.mlflow_tracker import default_uri
from romexp.tracking.summary import TABLE_METRICS, aggregate, markdown_table, resolve_keys, runs_frame


def load_runs(uri: str, experiment: str | None, sweep: str = "latest", extra_filter: str | None = None):
    from mlflow.tracking import MlflowClient

    if uri.startswith("sqlite:///") and not Path(uri[len("sqlite:///") :]).is_file():
        raise SystemExit(f"romexp-report: no tracking store at {uri} (run romexp first, or give --uri)")
    client = MlflowClient(tracking_uri=uri)
    if experiment is None:  # the experiment of the latest sweep in the store (presets name their own)
        latest = client.search_runs(
            [e.experiment_id for e in client.search_experiments()],
            filter_string="tags.`romexp.kind` = 'sweep'",
            order_by=["attributes.start_time DESC"],
            max_results=1,
        )
        experiment = client.get_experiment(latest[0].info.experiment_id).name if latest else "romexp"
    exp = client.get_experiment_by_name(experiment)
    if exp is None:
        names = [e.name for e in client.search_experiments()]
        raise SystemExit(f"romexp-report: experiment {experiment!r} not found at {uri}; available: {names}")
    filters = ["attributes.status = 'FINISHED'"]
    if sweep == "latest":
        parents = client.search_runs(
            [exp.experiment_id],
            filter_string="tags.`romexp.kind` = 'sweep'",
            order_by=["attributes.start_time DESC"],
            max_results=1,
        )
        if parents:
            filters.append(f"tags.mlflow.parentRunId = '{parents[0].info.run_id}'")
        else:
            filters.append("tags.`romexp.kind` != 'sweep'")
    elif sweep != "all":
        filters.append(f"tags.mlflow.parentRunId = '{sweep}'")
    if extra_filter:
        filters.append(extra_filter)
    runs = client.search_runs([exp.experiment_id], filter_string=" and ".join(filters), max_results=50000)
    df = runs_frame(runs)
    if "romexp.kind" in df.columns:
        df = df[df["romexp.kind"] != "sweep"]
    return df


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="romexp-report",
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="Table I: mean ± std (--stat sem: ± standard error) over the runs of each group\n"
        "(reads FINISHED runs only; KILLED and FAILED runs are left out).\n"
        "  d_f_km     distance to the target at the end (km)    twr50      fraction of states within 50 km\n"
        "  gamma_bar  mean cos(agent velocity, estimated wind)  u_rms_mps  RMS vertical speed command\n"
        "  runtime_s  wall time of the closed loop (RT)\n"
        "Any metric of the runs can be given to --metrics (j_cl, solve_p95_ms, field_rmse_mps, ...):\n"
        "the glossary is in `romexp --help` and docs/index.md (Metrics glossary).\n"
        "Example: romexp-report --by planner planner.horizon_h --metrics d_f_km twr50 j_cl",
    )
    p.add_argument(
        "--uri",
        default=None,
        help="tracking URI: sqlite:///path/mlflow.db or a server http://host:5000 "
        "(default: $MLFLOW_TRACKING_URI, else the sqlite store mlflow.db in $ROMEXP_OUTPUT_DIR or outputs)",
    )
    p.add_argument(
        "--experiment", default=None, help="experiment name (default: the one holding the latest sweep, else 'romexp')"
    )
    p.add_argument(
        "--stat",
        choices=("std", "sem"),
        default="std",
        help="spread after ±: std over the runs (default) or sem, the standard error of the mean",
    )
    p.add_argument("--by", nargs="+", default=["planner.horizon_h"], help="config keys to group by")
    p.add_argument("--sweep", default="latest", help="'latest' (default), 'all', or a parent run id")
    p.add_argument("--filter", default=None, help="extra MLflow filter, e.g. \"tags.`romexp.planner` = 'sqp'\"")
    p.add_argument("--metrics", nargs="+", default=list(TABLE_METRICS))
    p.add_argument("--out", default=None, help="the CSV (default: report.csv in $ROMEXP_OUTPUT_DIR or outputs)")
    p.add_argument(
        "--paired",
        action="append",
        default=None,
        metavar="A,B",
        help="paired differences A - B per unit between two groups of --by (repeatable); prints the benchmark tables",
    )
    p.add_argument("--unit", default=None, help="with --paired: the pairing key (default data.test_episode, else seed)")
    p.add_argument("--groups", default=None, help="with --paired: the groups and their order, comma-separated")
    a = p.parse_args(argv)
    out_dir = os.environ.get("ROMEXP_OUTPUT_DIR") or "outputs"  # paths.output_dir's default (docs/paths.md)
    a.out = a.out or str(Path(out_dir) / "report.csv")
    uri = a.uri or os.environ.get("MLFLOW_TRACKING_URI") or default_uri(out_dir)
    df = load_runs(uri, a.experiment, a.sweep, a.filter)
    if df.empty:
        print(f"romexp-report: no finished runs match in experiment {a.experiment!r} at {uri}", file=sys.stderr)
        return 1
    if a.paired:
        return paired_report(df, a)
    by = resolve_keys(df, a.by)
    agg = aggregate(df, by, a.metrics)
    print(markdown_table(agg, by, a.metrics, stat=a.stat))
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    agg.to_csv(a.out, index=False)
    print(f"\n({len(df)} runs; table written to {a.out})")
    return 0


def paired_report(df, a) -> int:
    """The ``--paired`` tables (module docstring); the per-unit rows to ``--out``."""
    import pandas as pd

    from romexp.tracking.paired import ESTIMATION, SUMMARY, paired_table, rows_from_frame, table

    if len(a.by) != 1:
        raise SystemExit(f"romexp-report: --paired groups by one key; got --by {' '.join(a.by)}")
    by = resolve_keys(df, a.by)[0]
    unit = a.unit or ("data.test_episode" if "data.test_episode" in df.columns else "seed")
    pairs = []
    for spec in a.paired:
        names = [s.strip() for s in spec.split(",")]
        if len(names) != 2 or not all(names):
            raise SystemExit(f"romexp-report: --paired {spec!r}: give two groups, A,B")
        pairs.append((names[0], names[1]))
    cols = [c for c in SUMMARY + ESTIMATION if c[0] in df.columns]
    try:
        rows, units = rows_from_frame(df, by, unit, [c[0] for c in cols], a.groups.split(",") if a.groups else None)
    except KeyError as exc:
        raise SystemExit(f"romexp-report: {exc.args[0]}") from exc
    missing = sorted({n for p in pairs for n in p if n not in rows})
    if missing:
        raise SystemExit(f"romexp-report: --paired: no finished runs of {missing} in --by {by}; groups: {list(rows)}")
    summary = [c for c in SUMMARY if c in cols]
    estimation = [c for c in ESTIMATION if c in cols]
    text = [f"## Mean ± SEM over {unit} (by {by})", "", table(rows, summary)]
    if estimation:
        text += ["", "## Estimation", "", table(rows, estimation)]
    text += ["", f"## Paired differences (per {unit}; mean ± SEM)", "", paired_table(rows, units, pairs)]
    print("\n".join(text))
    out = pd.DataFrame([{by: g, unit: u, **r} for g in rows for u, r in zip(units[g], rows[g])])
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    out.to_csv(a.out, index=False)
    print(f"\n({len(df)} runs; per-{unit} rows written to {a.out})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
