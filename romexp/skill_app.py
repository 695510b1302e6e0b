"""``romexp-skill``: forecast skill of a flow model alone, without a closed loop.

    romexp-skill flow_model=pod_opinf skill.max_lead_h=12
    romexp-skill -m flow_model=pod_galerkin,pod_galerkin_calibrated,pod_opinf,pod_dmd

Same configuration as ``romexp`` (data, flow_model, tracking, skill.*). Fits the model on the
training span, scores its forecasts on the test span against persistence
(``romexp.metrics.forecast_skill``; for a model anchored on a forecast also against the forecast
alone and persistence of the forecast error), prints the table, writes forecast_skill.csv and the plot
into the run directory and logs them as an MLflow run tagged ``romexp.kind=skill``.
Its primary config ``romexp/conf/skill.yaml`` is ``config.yaml`` with this command's own
``--help`` text.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from romexp import interrupts
from romexp.app import CONF_DIR
from romexp.cli import friendly_errors, run_cli


def run_skill(cfg: DictConfig, run_dir: Path, flow_model_name: str = "flow_model") -> dict:
    from romexp.configcheck import check_node
    from romexp.data.contract import validate_dataset
    from romexp.metrics.forecast_skill import forecast_skill, skill_metrics
    from romexp.plots import plot_forecast_skill

    for g in ("data", "flow_model", "tracking"):
        check_node(g, cfg[g])
    source, model, tracker = (instantiate(cfg[g], _convert_="all") for g in ("data", "flow_model", "tracking"))
    dt = float(cfg.scenario.dt_min) * 60.0
    tracker.start(
        OmegaConf.to_container(cfg, resolve=True), tags={"romexp.kind": "skill", "romexp.flow_model": flow_model_name}
    )
    status, reason = "FAILED", None
    try:
        data = source.load()
        validate_dataset(data.train, "data (train span)")
        validate_dataset(data.test, "data (test span)")
        t0 = time.perf_counter()
        model.fit(data.train)
        fit_s = time.perf_counter() - t0
        sk = cfg.get("skill", {}) or {}
        span_h = float(data.test["time"].values[-1] - data.test["time"].values[0]) / 3600.0
        df = forecast_skill(
            model,
            data.test,
            max_lead_h=min(float(sk.get("max_lead_h", 12.0)), span_h),
            lead_step_h=float(sk.get("lead_step_h", 1.0)),
            n_starts=int(sk.get("n_starts", 8)),
            dt_s=dt,
        )
        run_dir.mkdir(parents=True, exist_ok=True)
        df.to_csv(run_dir / "forecast_skill.csv", index=False)
        plot_forecast_skill({flow_model_name: df}, run_dir / "fig_forecast_skill.png")
        metrics = {**skill_metrics(df), "fit_time_s": fit_s, "n_modes": int(model.basis_.n_modes)}
        (run_dir / "metrics.json").write_text(json.dumps(metrics, indent=2))
        tracker.log_metrics(metrics)
        for f in ("forecast_skill.csv", "fig_forecast_skill.png", "metrics.json"):
            tracker.log_artifact(run_dir / f)
        print(f"forecast skill of {flow_model_name} ({model.basis_.n_modes} modes), field RMSE (m/s):")
        if "forecast_rmse_mps" in df.columns:
            print(
                "anchored on the forecast: model = forecast + ROM of its error, persistence = forecast + "
                "frozen error, forecast_rmse = the forecast alone"
            )
        print(df.to_string(index=False, float_format=lambda v: f"{v:.3f}"))
        status = "FINISHED"
        return metrics
    except BaseException as exc:
        if interrupts.is_interrupt(exc) or interrupts.pending() is not None:
            status, reason = "KILLED", interrupts.reason(exc)
            (run_dir / "metrics.json").unlink(missing_ok=True)
        else:
            reason = f"{type(exc).__name__}: {exc}"
        raise
    finally:
        tracker.end(status, reason)


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="skill")
@friendly_errors(app="romexp-skill")
def hydra_main(cfg: DictConfig) -> None:
    interrupts.install()
    hc = HydraConfig.get()
    name = str(hc.runtime.choices.get("flow_model", "flow_model"))
    if "run_name" in cfg.tracking and cfg.tracking.get("run_name") is None:
        cfg.tracking.run_name = f"skill:{name}"
    run_skill(cfg, Path(hc.runtime.output_dir), name)


def main() -> None:
    """The ``romexp-skill`` console script (signals and one-line errors as ``romexp``)."""
    import sys

    from romexp.presets import normalize_argv

    sys.argv[1:] = normalize_argv(sys.argv[1:])  # +experiment=NAME as experiment=NAME
    run_cli(hydra_main, CONF_DIR, "romexp-skill", config_name="skill")


if __name__ == "__main__":
    main()
