# @package _global_
# Identical-twin forecast experiment on the built-in Navier-Stokes wind: the same solver, restarted
# every 24 h from the truth plus a 1 m/s largest-scale perturbation and run with 10 % model error
# in viscosity and forcing (its error grows from 1 to ~1.5 m/s over 7 h, then saturates near
# 1.3 m/s), is the forecast beside the truth (train and test spans); the flow model is anchored on it (forecast + POD of its error, AR(1) per mode). Compare with flow_model=forecast
# (the forecast alone) or the error models forecast_pod_opinf / forecast_pod_dmd.
#   romexp +experiment=twin
#   romexp +experiment=twin flow_model=forecast
#   romexp-skill +experiment=twin
defaults:
  - override /flow_model: forecast_pod

data:
  forecast: true
  forecast_every_h: 24.0
  forecast_init_error_mps: 1.0
  forecast_perturbation_kmax: 1
  forecast_viscosity_error: 0.1
  forecast_forcing_error: 0.1
