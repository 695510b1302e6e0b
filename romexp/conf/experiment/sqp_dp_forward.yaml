# @package _global_
# The SQP (planner/sqp.yaml) started also from the forward-DP plan (planner/dp_forward.yaml) at every
# multistart, as experiment=sqp_dp does with the backward DP: the DP picks the layer globally on the
# SQP's horizon and cost, the SQP refines it locally in the spline wind with continuous inputs.
#   romexp 'experiment=[strato_48h,sqp_dp_forward]' planner.horizon_h=6
defaults:
  - /planner@planner.initial: dp_forward
  - override /planner: sqp

planner:
  initial:
    horizon_h: ${planner.horizon_h}
    cost: ${planner.cost}       # the DP's cost (exact indicator for twr); the SQP re-scores the start in its own
    spline_degree: ${planner.spline_degree}
