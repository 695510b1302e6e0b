# Gaussian-process correction of the field from the measured points (peer baseline; no model dynamics).
# Output: the GP posterior mean on the basis grid projected on the modes.
# Scales null = from the training forecast error's correlograms (model.error_scales_,
# romexp.rom.stationary.correlation_scales; needs an anchored model with error modes).
_target_: romexp.estimators.gp.GPCorrection
length_scale_km: null        # horizontal correlation length of the (error) field (strato 0-9: ~380 km)
length_scale_alt_km: null    # vertical correlation length (strato: ~0.34 km, levels nearly independent)
time_scale_h: null           # correlation time (strato: ~7 h)
window_h: 6.0                # measurements older than this are dropped
max_points: 300              # at most this many measured positions (the newest)
signal_std_mps: null         # prior std of each wind component; null = from the model's error statistics
