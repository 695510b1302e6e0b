# Floor baseline: hold the altitude (u = 0); predicted path by Euler with the forecast wind.
_target_: romexp.planners.baselines.HoldPlanner
horizon_h: 6.0       # only the length of the predicted path (same as the MPC planners)
spline_degree: 3
wind: forecast       # forecast | truth (the path predicted in the true wind of the test span)
