# @package _global_
# strato matrix configuration 'sqpdpf_ekf' (benchmarks/navigation.py MATRIX): experiment=sqp_dp_forward planner.horizon_h=6
defaults:
  - /planner@planner.initial: dp_forward
  - override /planner: sqp
planner:
  horizon_h: 6
  initial:
    horizon_h: ${planner.horizon_h}
    cost: ${planner.cost}
    spline_degree: ${planner.spline_degree}
benchmark:
  config: sqpdpf_ekf
