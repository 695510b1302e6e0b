# The SQP of planner/sqp.yaml started also from the forward-DP plan (planner/dp_forward.yaml) at every
# multistart, as planner/sqp_dp.yaml does with the backward DP: the DP picks the layer globally on the
# SQP's horizon and cost, the SQP refines it locally in the spline wind with continuous inputs.
defaults:
  - sqp
  - _self_

initial:
  _target_: romexp.planners.dp_forward.ForwardDPPlanner
  horizon_h: ${..horizon_h}
  cost: ${..cost}           # the DP's cost (exact indicator for twr); the SQP re-scores the start in its own
  w_p: ${..w_p}
  w_u: ${..w_u}
  w_terminal: ${..w_terminal}
  length_scale_km: ${..length_scale_km}
  w_shape: ${..w_shape}
  stage_min: 60.0
  cell_km: 10.0
  cell_alt_m: null
  n_alt: 25
  n_levels: 5
  refine: 1
  max_states: 50000
  spline_degree: ${..spline_degree}
