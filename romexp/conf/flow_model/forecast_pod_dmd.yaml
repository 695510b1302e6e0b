# Anchored POD with DMD on the error coefficients (affine a_{k+1} = A a_k + c, romexp.rom.dmd),
# fitted on snapshot pairs inside each forecast; see forecast_pod.yaml.
_target_: romexp.rom.anchored.ForecastAnchored
planning_tol_mps: 1.0e-3
error_model:
  _target_: romexp.rom.dmd.DMDModel
  n_modes: 10
  energy: null
  rank: null
  affine: true
  stabilize: true
  max_substep_s: 600.0
  bound_factor: 3.0
