# Extended Kalman filter on the modal coefficients (filterpy).
_target_: romexp.estimators.ekf.EKFEstimator
covariance: auto             # P0, Q from the training error statistics for forecast-anchored models (model), else diagonal (paper)
process_scale: 1.0           # model: Q = process_scale * residual_cov(dt)
process_std_frac: 0.3        # diagonal: model error per hour, as a fraction of each mode's RMS amplitude
representation_std_mps: null # unresolved wind at a sensor (m/s); null = from the discarded POD energy
initial_std_frac: 1.0        # P0 = initial_std_frac^2 * (coeff_cov_ | diag(POD energies))
