# Gaussian-process correction of the field from the measured points (peer baseline; no model dynamics).
# Output: the GP posterior mean on the basis grid projected on the modes.
_target_: romexp.estimators.gp.GPCorrection
length_scale_km: 300.0       # horizontal correlation length of the (error) field
length_scale_alt_km: 2.0     # vertical correlation length
time_scale_h: 6.0            # correlation time
window_h: 6.0                # measurements older than this are dropped
max_points: 300              # at most this many measured positions (the newest)
signal_std_mps: null         # prior std of each wind component; null = from the model's error statistics
