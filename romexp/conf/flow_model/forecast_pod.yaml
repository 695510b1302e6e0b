# Anchored POD (romexp.rom.anchored): wind = forecast + ebar + sum_i a_i phi_i, phi_i the POD modes
# of the forecast error (truth - forecast) over the training spans, each a_i an AR(1) relaxation
# da_i/dt = -(a_i - m_i)/tau_i fitted inside each forecast (romexp.rom.ar1). Needs a forecast in
# the data. Other error dynamics: flow_model=forecast_pod_opinf / forecast_pod_dmd, or
# flow_model.error_model._target_=romexp.rom.persistence.Persistence (persistence of the error).
_target_: romexp.rom.anchored.ForecastAnchored
planning_tol_mps: 1.0e-3
error_model:
  _target_: romexp.rom.ar1.DampedPersistence
  n_modes: 10          # error modes (the estimator's state)
  energy: null
  tau_min_h: 0.5       # relaxation times kept in [tau_min_h, tau_max_h]
  tau_max_h: .inf      # an error that does not decay on the training spans: persistence
  max_substep_s: 600.0
  bound_factor: 3.0
