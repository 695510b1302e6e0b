# The forecast alone (romexp.rom.anchored, error_model null): wind = the data's forecast, no error
# modes, no bias correction. The baseline every anchored model must beat. Needs a forecast in the
# data (data.forecast=true for navier_stokes, or experiment=twin).
_target_: romexp.rom.anchored.ForecastAnchored
error_model: null
planning_tol_mps: 1.0e-3   # the planner's copy of the forecast is exact to this (max norm, m/s)
