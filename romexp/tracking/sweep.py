"""Hydra callback: one MLflow parent run per multirun sweep, its jobs as nested child runs.

``on_multirun_start`` (in the launching process, before any job) opens the parent run and puts
its id in the environment (``ROMEXP_PARENT_RUN_ID``), which every job process inherits, also
under the joblib launcher; each job's tracker then tags its run ``mlflow.parentRunId``.
``on_multirun_end`` reads the children back, logs the sweep's summary table (CSV and markdown)
and comparison plots to the parent, says which jobs failed, and ends the parent run.
Jobs of a sweep do not raise out of the task (``romexp.app``), so one failure never stops the
others; the command still exits non-zero when any job failed.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

PARENT_ENV = "ROMEXP_PARENT_RUN_ID"


def _swept_keys(config: DictConfig) -> list[str]:
    """Config keys varied by the sweep's command-line overrides (``key=a,b``)."""
    keys = []
    for o in OmegaConf.to_container(config.hydra.overrides.task, resolve=False):
        k, _, v = str(o).lstrip("+~").partition("=")
        if "," in v or v.startswith(("range(", "choice(", "interval(", "glob(")):
            keys.append(k)
    return keys


class SweepCallback(Callback):
    def __init__(self, fail_exit: bool = True):
        self.fail_exit = fail_exit

    def _tracker(self, config: DictConfig):
        from hydra.utils import instantiate

        t = instantiate(config.tracking)
        return t if getattr(t, "enabled", False) else None

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        tracker = self._tracker(config)
        if tracker is None:
            return
        tracker.run_name = f"sweep:{','.join(_swept_keys(config)) or 'multirun'}"
        os.environ.pop(PARENT_ENV, None)
        params = {"sweep.overrides": " ".join(OmegaConf.to_container(config.hydra.overrides.task, resolve=False))}
        run_id = tracker.start(params, tags={"romexp.kind": "sweep"})
        os.environ[PARENT_ENV] = run_id
        self.tracker_ = tracker

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        tracker = getattr(self, "tracker_", None)
        if tracker is None:
            return
        from romexp.tracking.summary import aggregate, markdown_table, runs_frame

        parent = tracker.run_id_
        runs = tracker.client_.search_runs([tracker.client_.get_run(parent).info.experiment_id],
                                           filter_string=f"tags.mlflow.parentRunId = '{parent}'", max_results=5000)
        df = runs_frame(runs)
        failed = df[df.status != "FINISHED"] if len(df) else df
        keys = [k for k in _swept_keys(config) if k in df.columns and k != "seed"] or ["run_name"]
        with tempfile.TemporaryDirectory() as tmp:
            tmp = Path(tmp)
            df.to_csv(tmp / "sweep_runs.csv", index=False)
            ok = df[df.status == "FINISHED"]
            lines = [f"# Sweep {parent}", "", f"{len(df)} jobs, {len(failed)} failed", ""]
            if len(ok):
                agg = aggregate(ok, keys)
                agg.to_csv(tmp / "sweep_summary.csv", index=False)
                lines += [markdown_table(agg, keys), ""]
                try:
                    from romexp.plots import plot_sweep

                    plot_sweep(ok, x=keys[0], path=tmp / "sweep_metrics.png")
                except Exception as exc:  # a plot never loses the summary
                    lines.append(f"(sweep plot not drawn: {type(exc).__name__}: {exc})")
            if len(failed):
                lines += ["## Failed jobs", ""] + [f"- {r.run_name} ({r.status})" for r in failed.itertuples()]
            (tmp / "sweep_summary.md").write_text("\n".join(lines) + "\n")
            for f in sorted(tmp.iterdir()):
                tracker.log_artifact(f)
        tracker.log_metrics({"jobs": len(df), "jobs_failed": len(failed)})
        print("\n".join(lines))
        tracker.end("FINISHED" if not len(failed) else "FAILED")
        os.environ.pop(PARENT_ENV, None)
        if len(failed) and self.fail_exit:
            raise SystemExit(f"{len(failed)} of {len(df)} sweep jobs failed: "
                             + ", ".join(str(r) for r in failed.run_name))
