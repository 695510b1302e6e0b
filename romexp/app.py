"""The ``romexp`` command: a Hydra application over conf/ (``romexp --help`` lists the options)."""

from __future__ import annotations

import os
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

CONF_DIR = str(Path(__file__).resolve().parent.parent / "conf")


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="config")
def main(cfg: DictConfig) -> float:
    from romexp.experiment import run_experiment

    hc = HydraConfig.get()
    if cfg.tracking.get("run_name") is None and "run_name" in cfg.tracking:
        cfg.tracking.run_name = hc.job.override_dirname or "default"
    metrics = run_experiment(cfg, hc.runtime.output_dir)
    return float(metrics["d_f_km"])


if __name__ == "__main__":
    os.environ.setdefault("HYDRA_FULL_ERROR", "0")
    main()
