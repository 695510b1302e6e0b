# Anchored POD with operator inference on the error coefficients (quadratic b + L a + Q(a, a),
# romexp.rom.opinf), fitted inside each forecast; see forecast_pod.yaml.
_target_: romexp.rom.anchored.ForecastAnchored
planning_tol_mps: 1.0e-3
error_model:
  _target_: romexp.rom.opinf.OpInf
  n_modes: 10
  energy: null
  regularizers: [1.0e-6, 1.0e-5, 1.0e-4, 1.0e-3, 1.0e-2, 1.0e-1, 1.0, 10.0, 100.0]
  holdout_frac: 0.2
  max_substep_s: 600.0
  bound_factor: 3.0
