"""The ``romexp`` command: a Hydra application over romexp/conf/ (``romexp --help`` lists the options).

A single run that fails exits non-zero with the error (a data or config error as one line and
a hint, ``romexp.cli``). In a multirun sweep a failing job is reported (traceback in its run
directory's ``error.txt``, its MLflow run FAILED) and the other jobs go on; the sweep's summary
names the failures and the command exits non-zero. Ctrl-C or SIGTERM stops at once: the run
(and a sweep's parent) ends KILLED, no further job starts, exit code 130 / 143
(``romexp.interrupts``).
"""

from __future__ import annotations

import os
import sys
import traceback
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig

from romexp import interrupts
from romexp.cli import friendly_errors, run_cli
from romexp.console import capture_warnings
from romexp.paths import register_resolvers
from romexp.presets import normalize_argv
from romexp.tracking.sweep import KEYS_ENV, job_name

CONF_DIR = str(Path(__file__).resolve().parent / "conf")
register_resolvers()  # ${romexp.cache_dir:}, ${romexp.data_dir:} of conf/paths (romexp.paths)


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="config")
@friendly_errors
def hydra_main(cfg: DictConfig) -> float:
    from romexp.experiment import run_experiment

    interrupts.install()  # also in a launcher's worker process (joblib, submitit)
    capture_warnings()  # library warnings to the job's log file, not the console (romexp.console)

    hc = HydraConfig.get()
    multirun = hc.mode == RunMode.MULTIRUN
    # a sweep's job is named by what the sweep varies ('planner.horizon_h=0.5,seed=2')
    name = (
        (job_name(hc.overrides.task, os.environ.get(KEYS_ENV, "").split(",")) if multirun else None)
        or hc.job.override_dirname
        or "default"
    )
    if "run_name" in cfg.tracking and cfg.tracking.get("run_name") is None:
        cfg.tracking.run_name = name
    out = Path(hc.runtime.output_dir)
    if not multirun:  # data and config errors: one line (friendly_errors)
        return float(run_experiment(cfg, out)["d_f_km"])
    (out / "error.txt").unlink(missing_ok=True)  # a re-used sweep dir: no stale failure
    try:
        return float(run_experiment(cfg, out)["d_f_km"])
    except Exception as exc:
        interrupts.check(exc)  # an error caused by Ctrl-C stops the sweep, it is no failed job
        (out / "error.txt").write_text(traceback.format_exc())
        print(f"[romexp] job {hc.job.num} ({name}) failed: {type(exc).__name__}: {exc}")
        return float("nan")


def main() -> None:
    """The ``romexp`` console script (``romexp.cli.run_cli``: signals, one-line errors)."""
    if "--version" in sys.argv[1:] or "-V" in sys.argv[1:]:  # romexp's version, not Hydra's
        from romexp import __version__

        print(f"romexp {__version__}")
        return
    # MLflow's records go through Hydra's job logging (the console filter, the log file) instead of
    # MLflow's own stderr handler (romexp.console)
    os.environ.setdefault("MLFLOW_CONFIGURE_LOGGING", "false")
    sys.argv[1:] = normalize_argv(sys.argv[1:])  # +experiment=NAME as experiment=NAME (romexp.presets)
    run_cli(hydra_main, CONF_DIR, "romexp")


if __name__ == "__main__":
    main()
