# Extended Kalman filter on the modal coefficients (filterpy).
_target_: romexp.estimators.ekf.EKFEstimator
process_std_frac: 0.3        # model error per hour, as a fraction of each mode's RMS amplitude
representation_std_mps: null # unresolved wind at a sensor (m/s); null = from the discarded POD energy
initial_std_frac: 1.0        # P0 = initial_std_frac^2 * diag(POD energies)
