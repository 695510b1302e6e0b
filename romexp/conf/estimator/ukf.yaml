# Unscented Kalman filter on the modal coefficients (filterpy), same model and noise as ekf.
_target_: romexp.estimators.ukf.UKFEstimator
covariance: auto
process_scale: 1.0
process_std_frac: 0.3
representation_std_mps: null
initial_std_frac: 1.0
alpha: 0.5
beta: 2.0
kappa: 0.0
