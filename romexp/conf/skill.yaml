# romexp-skill: the romexp configuration (config.yaml) with this command's own --help text.
defaults:
  - config
  - _self_

hydra:
  help:
    app_name: romexp-skill
    header: |
      romexp-skill: forecast skill of a flow model alone (no closed loop): fit on the training
      span, forecast RMSE vs lead time on the test span, beside persistence.
      Usage: romexp-skill [group=option ...] [key=value ...]   (compare: romexp-skill -m flow_model=a,b)
      Writes forecast_skill.csv, fig_forecast_skill.png and metrics.json into the run directory
      and logs an MLflow run tagged romexp.kind=skill. Uses data, flow_model, scenario.dt_min,
      tracking and skill.* (max_lead_h, lead_step_h, n_starts); estimator/planner are not used.
    footer: |
      Metrics: forecast_rmse_<L>h / persistence_rmse_<L>h (m/s): volume-weighted RMS of the
      forecast (persistence: the projected start field held frozen) minus the true horizontal
      wind, L hours ahead, mean over skill.n_starts start times; fit_time_s; n_modes.
      Examples:
        romexp-skill flow_model=pod_opinf skill.max_lead_h=12
        romexp-skill -m flow_model=pod_galerkin,pod_galerkin_calibrated,pod_opinf,pod_dmd
      Docs: README.md and docs/. The closed loop: romexp --help.
