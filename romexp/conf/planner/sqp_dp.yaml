# The SQP of planner/sqp.yaml started also from the dynamic-programming plan (planner/dp.yaml):
# at every multistart (the first plan, after a failure and every multistart_every-th) the DP
# plan on the same forecast and actuator is one more start, always solved; the shifted warm
# start and the cold profiles stay. The DP picks the layer globally, the SQP refines it locally.
defaults:
  - sqp
  - _self_

initial:
  _target_: romexp.planners.dp.DPPlanner
  horizon_h: ${..horizon_h}
  cost: ${..cost}           # the DP's cost (exact indicator for twr); the SQP re-scores the start in its own
  w_p: ${..w_p}
  w_u: ${..w_u}
  w_terminal: ${..w_terminal}
  length_scale_km: ${..length_scale_km}
  w_shape: ${..w_shape}
  n_alt: 25
  n_levels: 5
  refine: 1
  refine_radius_km: null
  spline_degree: ${..spline_degree}
