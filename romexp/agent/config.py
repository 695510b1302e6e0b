"""A navigator from romexp's Hydra configs (the only module of ``romexp.agent`` that imports Hydra).

    Navigator.from_config(["flow_model=forecast_pod", "planner=dp", "scenario/actuator=rate_table",
                           "scenario.alt_min_km=15", "scenario.alt_max_km=19.5"])
composes ``romexp/conf/config.yaml`` (or ``config_dir``'s) with the overrides, checks and
instantiates the groups a navigator needs (flow_model, estimator, planner, scenario, data) as
``romexp`` does (``romexp.experiment``): the scenario gives the actuator, dt, radius and sensor
noise; the data group is kept as ``navigator.source`` so that ``fit()`` without data fits on its
train span. The tracking group is not built (a navigator logs nothing).
"""

from __future__ import annotations

from pathlib import Path

NEEDED = ("data", "flow_model", "estimator", "planner", "scenario")
CONF_DIR = Path(__file__).resolve().parents[1] / "conf"


def navigator_from_config(cls, overrides=(), config_dir=None, **kwargs):
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from romexp.experiment import ConfigError, build

    conf = Path(config_dir).resolve() if config_dir is not None else CONF_DIR
    if not (conf / "config.yaml").is_file():
        raise ConfigError(
            f"config_dir={str(config_dir)!r}: no config.yaml there; pass romexp's conf folder "
            "(or None for the packaged one)"
        )
    if isinstance(overrides, str):
        raise ConfigError(f"overrides={overrides!r}: must be a list of 'key=value' strings")
    saved = GlobalHydra.instance().hydra  # not None (is_initialized) inside a Hydra app
    if saved is not None:  # inside a Hydra app: compose in a fresh state, then give the app its own back
        GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(conf), version_base="1.3"):
            cfg = compose("config", overrides=list(overrides))
    finally:
        if saved is not None:
            GlobalHydra.instance().initialize(saved)
    parts = build(cfg, NEEDED)  # the same checks and error messages as a romexp run
    sc = parts["scenario"]
    nav = cls(
        parts["flow_model"],
        parts["estimator"],
        parts["planner"],
        actuator=sc.actuator,
        dt_s=sc.dt,
        radius_km=sc.radius_km,
        noise_mps=sc.noise_mps,
        u_max_mps=sc.u_max_mps,
        **kwargs,
    )
    nav.source = parts["data"]
    nav.config_ = cfg
    return nav
