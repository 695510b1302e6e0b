"""One experiment job, from a composed config to logged metrics (no Hydra needed here).

run_experiment(cfg, run_dir) instantiates every component (cheap; constructors validate
their parameters), opens the tracking run (checking the store), loads and validates the
data, fits the flow model, runs the closed loop, writes metrics.json, trajectory.nc and
config.yaml into ``run_dir`` and logs them. Any failure ends the tracking run as FAILED, an
interrupt (Ctrl-C, SIGTERM; ``romexp.interrupts``) as KILLED without metrics.json; the
reason is the run's tag ``romexp.end_reason``.
"""

from __future__ import annotations

import contextlib
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from romexp import interrupts
from romexp.configcheck import check_node
from romexp.data.contract import validate_dataset
from romexp.data.grid import Grid
from romexp.errors import ConfigError
from romexp.interfaces import planner_steps
from romexp.metrics import compute_metrics, format_table
from romexp.metrics.forecast_skill import forecast_skill, skill_metrics
from romexp.paths import register_resolvers
from romexp.sim import run_closed_loop
from romexp.sim.trajectory import trajectory_dataset
from romexp.sim.truth import TrueWind
from romexp.tracking.summary import is_series

register_resolvers()  # a config composed outside the console scripts resolves ${romexp.cache_dir:} too
GROUPS = ("data", "flow_model", "estimator", "planner", "scenario", "tracking")


def component_name(cfg: DictConfig, group: str) -> str:
    """The option name of a group (the yaml's stem) as Hydra recorded it, else its class."""
    try:
        from hydra.core.hydra_config import HydraConfig

        choice = HydraConfig.get().runtime.choices.get(group)
        if choice:
            return str(choice)
    except Exception:
        pass
    target = str(cfg[group].get("_target_", "?"))
    return target.rsplit(".", 1)[-1]


def preset_choices() -> dict[str, str]:
    """Tags ``romexp.<group>`` of the chosen options of the other top-level groups (``experiment``,
    ``benchmark``, ``strato_config``): what a sweep over presets groups its runs by."""
    try:
        from hydra.core.hydra_config import HydraConfig

        choices = HydraConfig.get().runtime.choices
    except Exception:  # not inside a Hydra job
        return {}
    return {
        f"romexp.{g}": str(v)
        for g, v in choices.items()
        if v is not None and g not in GROUPS and "/" not in g and not g.startswith("hydra")
    }


def build(cfg: DictConfig, groups: tuple[str, ...] = GROUPS) -> dict[str, Any]:
    """Check keys and types of every group of ``groups``, then instantiate it; errors name the key first."""
    parts = {}
    for g in groups:
        if g not in cfg:
            raise KeyError(f"config group '{g}' is missing from the composed config")
        check_node(g, cfg[g])
        try:
            parts[g] = instantiate(cfg[g], _convert_="all")
        except Exception as exc:
            cause = exc.__cause__ or exc
            raise ConfigError(f"{g} ({cfg[g].get('_target_', '?')}): {cause}") from exc
    if "scenario" in parts and "planner" in parts:
        planner_steps(parts["planner"], parts["scenario"].dt)  # horizon_h vs dt_min, before any data
    return parts


def run_experiment(cfg: DictConfig, run_dir: str | Path, quiet: bool = False) -> dict[str, float]:
    t_job = time.perf_counter()  # job_time_s: from here to just before the metrics are logged (JOB_TIME_DOC)
    if cfg.get("navigator") is not None:  # experiment=ble, ble_sqp: a navigator for another simulator
        raise ConfigError(
            "navigator: this preset configures a navigator for romexp-ble (docs/ble.md), not a closed-loop run; "
            "run it as `romexp-ble --seeds 1000-1009 --out FILE.json <the same overrides>`"
        )
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    parts = build(cfg)
    tracker = parts["tracking"]
    container = OmegaConf.to_container(cfg, resolve=True)
    tags = {f"romexp.{g}": component_name(cfg, g) for g in GROUPS if g != "tracking"}
    tags.update(preset_choices())
    tags["romexp.horizon_h"] = str(parts["planner"].horizon_h)
    tags["romexp.seed"] = str(cfg.get("seed", 0))
    tags["romexp.run_dir"] = str(run_dir.resolve())
    tags[CONFIG_HASH_TAG] = config_hash(container)
    (run_dir / "metrics.json").unlink(missing_ok=True)  # a re-used directory: no stale result
    tracker.start(params=container, tags=tags)
    status, reason = "FAILED", None
    try:
        done = finished_before(tracker, tags[CONFIG_HASH_TAG]) if cfg.get("resume", False) else None
        if done is not None:  # resume: this config already finished in the store; its metrics, not a rerun
            metrics = {k: v for k, v in done.data.metrics.items() if not is_series(k)}
            origin = done.data.tags.get(RESUMED_TAG, done.info.run_id)
            tracker.set_tags({RESUMED_TAG: origin})
            tracker.log_metrics(metrics)
            (run_dir / "metrics.json").write_text(json.dumps(metrics, indent=2))
            if not quiet:
                print(f"[romexp] skipped: this config finished as run {origin} (resume=true); its metrics reused")
            status = "FINISHED"
            return metrics
        t0 = time.perf_counter()
        data, dcache = load_data(cfg, parts["data"])
        validate_dataset(data.train, "data (train span)")
        validate_dataset(data.test, "data (test span)")
        parts["scenario"].check_domain(Grid.from_dataset(data.test))  # band vs data and actuator, before the fit
        t_data = time.perf_counter() - t0
        t1 = time.perf_counter()
        model, cache = fit_flow_model(
            cfg, parts["flow_model"], data.train, None if dcache is None else dcache.train_digest
        )
        t_fit = time.perf_counter() - t1
        cache_tags = {}  # logged with the metrics, in one call
        if cache is not None:
            cache_tags.update({"romexp.fit_cache": "hit" if cache.hit else "miss", "romexp.fit_cache_key": cache.key})
        if dcache is not None:
            cache_tags.update(
                {"romexp.data_cache": "hit" if dcache.hit else "miss", "romexp.data_cache_key": dcache.key}
            )
        result = run_closed_loop(
            data,
            model,
            parts["estimator"],
            parts["planner"],
            parts["scenario"],
            seed=int(cfg.get("seed", 0)),
            progress=bool(cfg.get("progress", False)),
        )
        metrics = compute_metrics(result)
        metrics.update(
            {
                "data_time_s": t_data,
                "fit_time_s": t_fit,
                "jit_compile_s": float(getattr(result, "jit_compile_s", 0.0)),
                "n_modes": int(model.basis_.n_modes),
                "horizon_steps": int(result.plans[0].size) if result.plans else 0,
            }
        )
        if cache is not None:
            metrics["fit_cache_hit"] = int(cache.hit)
        if dcache is not None:
            metrics["data_cache_hit"] = int(dcache.hit)
        skill = _forecast_skill(cfg, model, data, parts["scenario"].dt)
        if skill is not None:
            metrics.update(skill_metrics(skill))
            skill.to_csv(run_dir / "forecast_skill.csv", index=False)
        (run_dir / "config.yaml").write_text(config_yaml(container))
        trajectory_dataset(result).to_netcdf(run_dir / "trajectory.nc")
        for name in ("config.yaml", "trajectory.nc", "forecast_skill.csv"):
            if (run_dir / name).exists():
                tracker.log_artifact(run_dir / name)
        if per_run_extra(cfg.get("figures", None)):
            from romexp.data.contract import error_dataset, has_forecast
            from romexp.plots import figures_for_run

            shown = (
                error_dataset(data.test) if getattr(model, "anchored", False) and has_forecast(data.test) else data.test
            )  # an anchored model's basis describes the forecast error
            for fig in figures_for_run(
                result, model.basis_, TrueWind(shown, model.basis_.components), run_dir / "figures", skill_df=skill
            ):
                tracker.log_artifact(fig, "figures")
        metrics["job_time_s"] = time.perf_counter() - t_job
        metrics["overhead_s"] = metrics["job_time_s"] - metrics["runtime_s"]
        (run_dir / "metrics.json").write_text(json.dumps(metrics, indent=2))
        d = np.linalg.norm(result.x[:, :2] - result.target[None], axis=1) / 1e3
        tracker.log_results(  # tags, metrics and series in as few calls as the store allows
            metrics,
            {
                "distance_km": d[1:],
                "altitude_km": result.x[1:, 2] / 1e3,
                "u_z_mps": result.u,
                "field_rmse_mps": result.field_rmse,
                "solve_time_ms": result.solve_time * 1e3,
            },
            cache_tags,
        )
        tracker.log_artifact(run_dir / "metrics.json")
        if not quiet:
            print(format_table(metrics, title=f"romexp metrics ({run_dir})"))
        status = "FINISHED"
        if not quiet and per_run_extra(None):  # a single run: where to look at it (a sweep prints its table's link)
            for line in [*_ui_link(tracker), *_log_file_line()]:
                print(line)
        return metrics
    except BaseException as exc:
        if interrupts.is_interrupt(exc) or interrupts.pending() is not None:  # Ctrl-C / SIGTERM (also as a
            # solver error): KILLED, and nothing left that looks like a result
            status, reason = "KILLED", interrupts.reason(exc)
            (run_dir / "metrics.json").unlink(missing_ok=True)
        else:
            reason = f"{type(exc).__name__}: {exc}"
            with contextlib.suppress(Exception):  # the reason, visible in the run (and the sweep summary)
                tracker.set_tags({"romexp.error": reason[:5000]})
        raise
    finally:
        tracker.end(status, reason)


JOB_TIME_DOC = """``job_time_s``: the job's wall time from the start of ``run_experiment`` (components built,
the run opened, data loaded, the model fitted or loaded, the closed loop, the files written, the
artifacts and figures logged) to just before its metrics are logged; ``overhead_s`` = ``job_time_s``
- ``runtime_s`` (the closed loop's own time): the per-job overhead beyond the closed loop. Not in
it: the launcher's work before the job (Hydra composing the job's config, a new process's imports)
and the last store calls (the metrics, metrics.json, the run's end); ``benchmarks/fit_cache.py``
also prints a sweep's marginal wall time per job, which includes them."""

CONFIG_HASH_TAG = "romexp.config_hash"
RESUMED_TAG = "romexp.resumed_from"
UNHASHED = ("tracking", "progress", "resume", "hydra", "fit_cache", "data_cache", "paths")
"""Config keys that do not change a run's numbers: left out of its config hash."""


def config_hash(container) -> str:
    """SHA-256 (hex, 16 digits) of the resolved config without the keys of UNHASHED, and romexp's
    version: two jobs with equal hashes compute the same metrics (timings aside)."""
    import hashlib

    from romexp import __version__

    kept = {str(k): v for k, v in container.items() if k not in UNHASHED}
    text = json.dumps({"romexp": __version__, "config": kept}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def finished_before(tracker, chash: str):
    """A FINISHED run of the tracker's experiment with config hash ``chash`` (not the open run), or None."""
    if not getattr(tracker, "enabled", False):
        return None
    runs = tracker._retry(
        tracker.client_.search_runs,
        [tracker.experiment_id_],
        filter_string=f"tags.`{CONFIG_HASH_TAG}` = '{chash}' and attributes.status = 'FINISHED'",
        order_by=["attributes.start_time ASC"],
        max_results=1,
    )
    return runs[0] if runs else None


def config_yaml(container) -> str:
    """The resolved config as ``OmegaConf.to_yaml(cfg, resolve=True)`` writes it, from its container."""
    import yaml  # type: ignore[import-untyped]
    from omegaconf._utils import get_omega_conf_dumper

    return yaml.dump(
        container, default_flow_style=False, allow_unicode=True, sort_keys=False, Dumper=get_omega_conf_dumper()
    )


def load_data(cfg: DictConfig, source):
    """``source.load()``, through the data cache (``romexp.data.cache``) unless the config's
    ``data_cache.enabled`` is false; (data, DataCacheInfo or None when off or not cacheable)."""
    dc = cfg.get("data_cache", None) or {}
    if not dc.get("enabled", False):
        return source.load(), None
    from romexp.data.cache import load_cached

    data_cfg = OmegaConf.to_container(cfg.data, resolve=True)
    assert isinstance(data_cfg, dict)
    return load_cached(source, {str(k): v for k, v in data_cfg.items()}, dc.get("dir", None))


def fit_flow_model(cfg: DictConfig, model, train, data_digest: str | None = None):
    """``model`` fitted on ``train``, through the fit cache (``romexp.rom.cache``) unless the
    config's ``fit_cache.enabled`` is false; (fitted model, CacheInfo or None when off).
    ``data_digest``: ``train``'s content digest when known (the data cache's), not hashed again."""
    fc = cfg.get("fit_cache", None) or {}
    if not fc.get("enabled", False):
        model.fit(train)
        return model, None
    from romexp.rom.cache import fit_cached

    model_cfg = OmegaConf.to_container(cfg.flow_model, resolve=True)
    assert isinstance(model_cfg, dict)
    return fit_cached(model, train, {str(k): v for k, v in model_cfg.items()}, fc.get("dir", None), data_digest)


def _ui_link(tracker) -> list[str]:
    link = getattr(tracker, "ui_link", None)
    return link() if callable(link) else []


def _log_file_line() -> list[str]:
    """'log: <file>' of the Hydra job (every record, also those the console leaves out), else []."""
    try:
        from hydra.core.hydra_config import HydraConfig

        name = HydraConfig.get().job_logging["handlers"]["file"]["filename"]
    except Exception:
        return []
    return [f"log (warnings and library messages too): {name}"] if name and Path(name).is_file() else []


def per_run_extra(value) -> bool:
    """The per-run figures and forecast skill (config ``figures``, ``skill.enabled``): true/false
    as given; null (the default) = on for a single run, off for the jobs of a multirun sweep,
    where they cost more than a short job's closed loop (``make bench``, overhead rows)."""
    if value is not None:
        return bool(value)
    try:
        from hydra.core.hydra_config import HydraConfig
        from hydra.types import RunMode

        return HydraConfig.get().mode != RunMode.MULTIRUN
    except Exception:  # not inside a Hydra job (run_experiment from Python): a single run
        return True


def _forecast_skill(cfg: DictConfig, model, data, dt: float):
    """Forecast RMSE vs lead on the test span (config key ``skill``; None when switched off)."""
    sk = cfg.get("skill", {}) or {}
    if not per_run_extra(sk.get("enabled", None)):
        return None
    span_h = float(data.test["time"].values[-1] - data.test["time"].values[0]) / 3600.0
    max_lead = min(float(sk.get("max_lead_h", 12.0)), span_h)
    return forecast_skill(
        model,
        data.test,
        max_lead_h=max_lead,
        lead_step_h=float(sk.get("lead_step_h", 1.0)),
        n_starts=int(sk.get("n_starts", 8)),
        dt_s=dt,
    )
