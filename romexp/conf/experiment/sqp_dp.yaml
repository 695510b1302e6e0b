# @package _global_
# The SQP (planner/sqp.yaml) started also from the backward-DP plan (planner/dp.yaml): at every
# multistart (the first plan, after a failure and every multistart_every-th) the DP plan on the same
# forecast, actuator, horizon and cost is one more start, always solved; the shifted warm start and
# the cold profiles stay. The DP picks the layer globally, the SQP refines it locally.
#   romexp experiment=sqp_dp
defaults:
  - /planner@planner.initial: dp
  - override /planner: sqp

planner:
  initial:
    horizon_h: ${planner.horizon_h}
    cost: ${planner.cost}       # the DP's cost (exact indicator for twr); the SQP re-scores the start in its own
    spline_degree: ${planner.spline_degree}
