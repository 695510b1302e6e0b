"""The ``romexp`` command: a Hydra application over conf/ (``romexp --help`` lists the options).

A single run that fails exits non-zero with the error. In a multirun sweep a failing job is
reported (traceback in its run directory's ``error.txt``, its MLflow run FAILED) and the
other jobs go on; the sweep's summary names the failures and the command exits non-zero.
"""

from __future__ import annotations

import traceback
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig

CONF_DIR = str(Path(__file__).resolve().parent.parent / "conf")


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="config")
def main(cfg: DictConfig) -> float:
    from romexp.experiment import run_experiment

    hc = HydraConfig.get()
    if "run_name" in cfg.tracking and cfg.tracking.get("run_name") is None:
        cfg.tracking.run_name = hc.job.override_dirname or "default"
    out = Path(hc.runtime.output_dir)
    if hc.mode != RunMode.MULTIRUN:
        return float(run_experiment(cfg, out)["d_f_km"])
    try:
        return float(run_experiment(cfg, out)["d_f_km"])
    except Exception as exc:
        (out / "error.txt").write_text(traceback.format_exc())
        print(f"[romexp] job {hc.job.num} ({hc.job.override_dirname}) failed: {type(exc).__name__}: {exc}")
        return float("nan")


if __name__ == "__main__":
    main()
