# @package _global_
# Identical-twin forecast experiment on the built-in Navier-Stokes wind: the same solver, restarted
# every 24 h from the truth plus a 1 m/s largest-scale perturbation and run with 10 % model error
# in viscosity and forcing (its error grows from 1 to ~1.5 m/s over 7 h, then saturates near
# 1.3 m/s), is the forecast beside the truth (train and test spans); the flow model is anchored on
# it: forecast + stationary (Karhunen-Loeve) error modes, AR(1) per mode, as the strato preset.
# With the sample POD of the errors (flow_model=forecast_pod) the EKF made the twin's field worse
# (+0.048 +- 0.008 m/s over 5 seeds); with the stationary modes the error ROM beats persistence of
# the error at every lead 1-12 h (benchmarks/results/twin.md). Compare with flow_model=forecast
# (the forecast alone) or the error models forecast_pod / forecast_pod_opinf / forecast_pod_dmd.
#   romexp experiment=twin
#   romexp experiment=twin flow_model=forecast
#   romexp-skill experiment=twin
defaults:
  - override /flow_model: forecast_pod_stationary

data:
  forecast: true
  forecast_every_h: 24.0
  forecast_init_error_mps: 1.0
  forecast_perturbation_kmax: 1
  forecast_viscosity_error: 0.1
  forecast_forcing_error: 0.1
