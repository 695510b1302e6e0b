# The forecast plus an AR(1) model of its error on STATIONARY error modes (romexp.rom.stationary):
# the Karhunen-Loeve modes of the error covariance estimated under horizontal stationarity (pooled
# over all points, times and training episodes), the error's mean shrunk toward 0 (James-Stein over
# the episodes), and P0 / Q of the filters from that covariance (romexp.rom.anchored). For errors
# seen in few independent episodes (strato) the sample POD of forecast_pod overfits them.
_target_: romexp.rom.anchored.ForecastAnchored
planning_tol_mps: 1.0e-3
error_model:
  _target_: romexp.rom.ar1.DampedPersistence
  modes: stationary
  n_modes: 60          # error modes (the estimator's state); validated on strato 0-9
  energy: null
  tau_min_h: 0.5
  tau_max_h: 48.0      # a stationary error decorrelates; slower than the episodes (48 h) cannot be fitted
  max_substep_s: 600.0
  bound_factor: 3.0
