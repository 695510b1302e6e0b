"""A navigator from romexp's Hydra configs (the only module of ``romexp.agent`` that imports Hydra).

    Navigator.from_config(["flow_model=forecast_pod", "planner=dp", "scenario/actuator=rate_table",
                           "scenario.alt_min_km=15", "scenario.alt_max_km=19.5"])
composes ``romexp/conf/config.yaml`` (or ``config_dir``'s) with the overrides, checks and
instantiates the groups a navigator needs (flow_model, estimator, planner, scenario, data) as
``romexp`` does (``romexp.experiment``): the scenario gives the actuator, dt, radius and sensor
noise; the data group is kept as ``navigator.source`` so that ``fit()`` without data fits on its
train span (``fit_on="train"``, default) or on every episode (``fit_on="all"``, ``data=strato``:
nothing held out, as a navigator flown in another simulator needs). The tracking group is not
built (a navigator logs nothing).

Only what a navigator needs of the scenario is checked: the planner's horizon (and
``planner.stage_min``) must be whole steps of ``scenario.dt_min``; ``scenario.duration_h`` is the
closed loop's episode length (``reset``'s ``t_end`` sets the navigator's), so it need not be a
multiple of ``dt_min``.
"""

from __future__ import annotations

import math
from pathlib import Path

NEEDED = ("data", "flow_model", "estimator", "planner", "scenario")
CONF_DIR = Path(__file__).resolve().parents[1] / "conf"


def navigator_from_config(cls, overrides=(), config_dir=None, **kwargs):
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from omegaconf import open_dict

    from romexp.agent.checks import check_fit_on, check_steps
    from romexp.errors import NavigatorError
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
    fit_on = check_fit_on(kwargs.get("fit_on", "train"))  # before the data are built
    # the same checks and error messages as a romexp run, but for the closed loop's duration
    parts = build(cfg, tuple(g for g in NEEDED if g != "scenario"))
    parts["scenario"] = build(_one_step_episode(cfg, open_dict), ("scenario",))["scenario"]
    sc = parts["scenario"]
    check_steps(parts["planner"], sc.dt, dt_key="scenario.dt_min")
    if fit_on == "all" and not callable(getattr(parts["data"], "load_all", None)):
        raise NavigatorError(
            f"fit_on='all': data ({cfg.data.get('_target_', '?')}) is no set of episodes to fit on all of; "
            "use data=strato, or fit_on='train'"
        )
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


def _one_step_episode(cfg, open_dict):
    """A copy of ``cfg`` whose scenario lasts one ``dt_min`` (so any dt is a whole number of steps
    of it): the closed loop's ``duration_h`` is no navigator setting. Left as it is when ``dt_min``
    is not a positive number (the scenario's own check names it)."""
    from omegaconf import OmegaConf

    out = cfg.copy()
    dt = OmegaConf.select(out, "scenario.dt_min", throw_on_missing=False)
    if isinstance(dt, (int, float)) and not isinstance(dt, bool) and math.isfinite(dt) and dt > 0:
        with open_dict(out):
            out.scenario.duration_h = float(dt) / 60.0
    return out
