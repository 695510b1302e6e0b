"""Hydra callback: one MLflow parent run per multirun sweep, its jobs as nested child runs.

``on_multirun_start`` (in the launching process, before any job) opens the parent run (which
also creates an embedded SQLite store before any job touches it) and hands every job its id
(``ROMEXP_PARENT_RUN_ID``) and the swept keys (``ROMEXP_SWEEP_KEYS``) as environment variables,
through ``hydra.job.env_set`` of the jobs' configs: Hydra composes each job's config from the
sweep's hydra overrides wherever the job runs, so the ids reach joblib/loky workers (also
reused ones from an earlier sweep in the same process), SLURM jobs and Ray workers on other
hosts alike. Each job's tracker tags its run ``mlflow.parentRunId``; the app names it by the
swept values under short names (``h=0.5,seed=2``, ``job_name``).
``on_multirun_end`` reads the children back, logs the sweep's summary table (CSV and markdown)
and comparison plots to the parent, says which jobs failed (runs not FINISHED, and jobs that
failed before their run existed, found by the ``error.txt`` the app writes into their
directory), and ends the parent run. Jobs of a sweep do not raise out of the task
(``romexp.app``), so one failure never stops the others; the command still exits non-zero
when any job failed.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from romexp.presets import preset_choice
from romexp.tracking.mlflow_tracker import preset_experiment
from romexp.tracking.ui_view import runs_url, sweeps_url

PARENT_ENV = "ROMEXP_PARENT_RUN_ID"
KEYS_ENV = "ROMEXP_SWEEP_KEYS"


def _task_overrides(config: DictConfig) -> list[str]:
    """The job's command-line overrides as given (``key=value``, interpolations unresolved)."""
    task = OmegaConf.to_container(config.hydra.overrides.task, resolve=False)
    assert isinstance(task, list)  # hydra.overrides.task is a list of strings
    return [str(o) for o in task]


def _swept_keys(config: DictConfig) -> list[str]:
    """Config keys the sweep varies: sweep overrides (``key=a,b``, ``range(..)``, ...) of the
    command line and of ``hydra.sweeper.params`` (a preset's grid); the command line wins."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    lines = []
    params = OmegaConf.select(config, "hydra.sweeper.params", default=None)
    if params:
        lines += [f"{k}={v}" for k, v in params.items()]
    lines += _task_overrides(config)
    swept: dict[str, bool] = {}
    try:
        parsed = OverridesParser.create().parse_overrides(lines)
    except Exception:  # a sweeper plugin's own syntax: the keys only name the runs and the table
        return []
    for o in parsed:
        swept[o.key_or_group] = o.is_sweep_override()
    return [k for k, v in swept.items() if v]


SHORT_KEYS = {"horizon_h": "h"}
"""Run names use the last part of a swept key, shortened further where listed ('planner.horizon_h' -> 'h')."""


def short_keys(keys) -> dict[str, str]:
    """{swept key: short name}: the key's last dotted part (or its SHORT_KEYS alias); a name that
    two keys share keeps more parts ('data.nx', 'rom.nx')."""
    keys = list(keys)
    out = {}
    for k in keys:
        parts = k.lstrip("+~").split(".")
        for n in range(1, len(parts) + 1):
            cand = ".".join(parts[-n:])
            cand = SHORT_KEYS.get(cand, cand) if n == 1 else cand
            clash = [o for o in keys if o != k and o.lstrip("+~").split(".")[-n:] == parts[-n:]]
            if not clash:
                break
        out[k] = cand
    return out


def job_name(task_overrides, keys) -> str | None:
    """'h=0.5,seed=2': a job's values of the swept ``keys`` under their short names (None if none)."""
    keys = [k for k in keys if k]
    short = short_keys(keys)
    picked = []
    for o in task_overrides:
        k, _, v = str(o).lstrip("+~").partition("=")
        if k in short:
            picked.append(f"{short[k]}={v}")
    return ",".join(sorted(picked)) or None


def _pass_env_to_jobs(config: DictConfig, env: dict[str, str]) -> None:
    """Append ``++hydra.job.env_set.K='v'`` to the sweep's hydra overrides: every job config is
    composed from them (by any launcher, in any process), and Hydra sets env_set around the job."""
    from omegaconf import open_dict, read_write

    with read_write(config.hydra), open_dict(config.hydra):
        for k, v in env.items():
            config.hydra.overrides.hydra.append(f"++hydra.job.env_set.{k}='{v}'")


def _failed_before_tracking(config: DictConfig, run_dirs: set[str], keys) -> list[tuple[str, str]]:
    """(name, error) of the jobs whose directory holds an error.txt but that have no run."""
    out = []
    root = Path(str(config.hydra.sweep.dir))
    for err in sorted(root.rglob("error.txt")) if root.is_dir() else []:
        job_dir = err.parent
        if str(job_dir.resolve()) in run_dirs:
            continue
        ov = job_dir / ".hydra" / "overrides.yaml"
        name = job_name(OmegaConf.load(ov), keys) if ov.exists() else None
        lines = err.read_text().strip().splitlines()
        out.append((name or job_dir.name, lines[-1] if lines else "?"))
    return out


class SweepCallback(Callback):
    """Hydra swallows exceptions raised by callbacks (a warning, exit code 0), so what must stop
    the command (an unreachable store at the start, failed jobs at the end) raises SystemExit."""

    def __init__(self, fail_exit: bool = True):
        self.fail_exit = fail_exit

    def _tracker(self, config: DictConfig):
        from hydra.utils import instantiate

        t = instantiate(config.tracking)
        return t if getattr(t, "enabled", False) else None

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        self.tracker_ = None
        for k in (PARENT_ENV, KEYS_ENV):
            os.environ.pop(k, None)
        try:
            tracker = self._tracker(config)
        except Exception as exc:
            raise SystemExit(f"romexp: tracking ({type(exc).__name__}): {exc}") from exc
        keys = _swept_keys(config)
        if tracker is None:  # the jobs are still named by the swept values
            os.environ[KEYS_ENV] = ",".join(keys)
            _pass_env_to_jobs(config, {KEYS_ENV: ",".join(keys)})
            return
        tracker.run_name = f"sweep:{','.join(short_keys(keys).values()) or 'multirun'}"
        if not tracker.experiment:  # the preset's name, as the jobs resolve it from their own config
            tracker.experiment = preset_experiment(
                preset_choice(
                    OmegaConf.select(config, "hydra.runtime.choices", default=None),
                    OmegaConf.select(config, "hydra.overrides.task", default=None),
                )
            )
        grid = OmegaConf.select(config, "hydra.sweeper.params", default=None)
        params = {
            "sweep.overrides": " ".join(_task_overrides(config)),
            "sweep.keys": ",".join(keys),
            "sweep.params": " ".join(f"{k}={v}" for k, v in (grid or {}).items()),
            "sweep.launcher": str(OmegaConf.select(config, "hydra.launcher._target_", default="?")),
        }
        try:
            run_id = tracker.start(
                params, tags={"romexp.kind": "sweep", "romexp.sweep_dir": str(config.hydra.sweep.dir)}
            )
        except Exception as exc:  # e.g. an unreachable server: stop before any job is launched
            raise SystemExit(f"romexp: {exc}") from exc
        with contextlib.suppress(Exception):  # the UI view is a convenience; never stops a sweep
            tracker.add_view_columns(keys)
        env = {PARENT_ENV: run_id, KEYS_ENV: ",".join(keys)}
        os.environ.update(env)  # the basic launcher runs the jobs in this process
        _pass_env_to_jobs(config, env)  # any launcher, any process
        self.tracker_ = tracker

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        tracker = getattr(self, "tracker_", None)
        try:
            if tracker is None:  # no tracking: the jobs' error.txt files still say what failed
                failed = [(n, "failed", e) for n, e in _failed_before_tracking(config, set(), _swept_keys(config))]
                root = Path(str(config.hydra.sweep.dir))
                n_jobs = max(len(list(root.rglob(".hydra"))) if root.is_dir() else 0, len(failed))
                if failed:
                    print("\n".join(["## Failed jobs", ""] + [f"- {n}: {e}" for n, _, e in failed]))
            else:
                failed, n_jobs = self._summarize(config, tracker)
        except Exception as exc:
            if tracker is not None:
                with contextlib.suppress(Exception):
                    tracker.end("FAILED")
            raise SystemExit(f"romexp: the sweep's summary failed ({type(exc).__name__}: {exc})") from exc
        finally:
            for k in (PARENT_ENV, KEYS_ENV):
                os.environ.pop(k, None)
        if failed and self.fail_exit:
            raise SystemExit(f"{len(failed)} of {n_jobs} sweep jobs failed: " + ", ".join(str(f[0]) for f in failed))

    def _summarize(self, config: DictConfig, tracker) -> tuple[list[tuple[str, str, str]], int]:
        """Log the summary to the parent run, end it; the failed jobs (name, status, error) and the job count."""
        from romexp.tracking.summary import (
            aggregate,
            group_metrics,
            markdown_table,
            plot_axes,
            resolve_keys,
            runs_frame,
        )

        parent = tracker.run_id_
        runs = tracker._retry(
            tracker.client_.search_runs,
            [tracker.client_.get_run(parent).info.experiment_id],
            filter_string=f"tags.mlflow.parentRunId = '{parent}'",
            max_results=5000,
        )
        df = runs_frame(runs)
        swept = _swept_keys(config)
        bad = df[df.status != "FINISHED"] if len(df) else df
        errors = bad["romexp.error"] if "romexp.error" in bad.columns else [""] * len(bad)
        failed = [
            (n, st, e if isinstance(e, str) else "")
            for n, st, e in zip(bad.get("run_name", []), bad.get("status", []), errors)
        ]
        run_dirs = set(df["romexp.run_dir"].dropna()) if "romexp.run_dir" in df.columns else set()
        failed += [(n, "no run", e) for n, e in _failed_before_tracking(config, run_dirs, swept)]
        n_jobs = len(df) + sum(1 for f in failed if f[1] == "no run")
        ok = df[df.status == "FINISHED"] if len(df) else df
        keys = [k for k in resolve_keys(ok, [k for k in swept if k != "seed"]) if k in ok.columns]
        if not keys:
            keys = ["romexp.planner"] if "romexp.planner" in ok.columns else ["run_name"]
        short = short_keys([k.removeprefix("romexp.") for k in keys])
        short = {k: short[k.removeprefix("romexp.")] for k in keys}
        overrides = " ".join(_task_overrides(config))
        metrics: dict[str, float] = {"jobs": n_jobs, "jobs_failed": len(failed)}
        with tempfile.TemporaryDirectory() as tmpdir:
            tmp = Path(tmpdir)
            df.to_csv(tmp / "sweep_runs.csv", index=False)
            lines = [
                f"# {tracker.run_name} ({tracker.experiment_})",
                "",
                f"{n_jobs} jobs, {len(failed)} failed; mean ± std over the runs of each group (seeds)",
                "",
            ]
            if len(ok):
                agg = aggregate(ok, keys)
                agg.to_csv(tmp / "sweep_summary.csv", index=False)
                metrics.update(group_metrics(agg, keys, short))
                lines += [markdown_table(agg, keys), ""]
                try:
                    from romexp.plots import plot_sweep

                    x, hue = plot_axes(ok, keys, swept)
                    plot_sweep(ok, x=x, hue=hue, path=tmp / "sweep_metrics.png")
                except Exception as exc:  # a plot never loses the summary
                    lines.append(f"(sweep plot not drawn: {type(exc).__name__}: {exc})")
            if failed:
                lines += (
                    ["## Failed jobs", ""] + [f"- {n} ({st})" + (f": {e}" if e else "") for n, st, e in failed] + [""]
                )
            lines += [
                "The same per group in this run's metrics `<metric>_mean/<group>`, `<metric>_sem/<group>`; "
                "the jobs are its child runs. Command:",
                "",
                f"`romexp -m {overrides}`",
            ]
            (tmp / "sweep_summary.md").write_text("\n".join(lines) + "\n")
            for f in sorted(tmp.iterdir()):
                tracker.log_artifact(f)
        tracker.set_description("\n".join(lines))
        server = tracker.uri_ if tracker.uri_.startswith("http") else "http://127.0.0.1:5000"  # make ui's address
        lines += [
            "",
            f"MLflow runs table: {runs_url(server, tracker.experiment_id_)}",
            f"MLflow sweeps (this summary): {sweeps_url(server, tracker.experiment_id_)}",
        ]
        tracker.log_metrics(metrics)
        print("\n".join(lines))
        tracker.end("FINISHED" if not failed else "FAILED")
        return failed, n_jobs
