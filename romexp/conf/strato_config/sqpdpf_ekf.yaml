# @package _global_
# strato matrix configuration 'sqpdpf_ekf' (benchmarks/navigation.py MATRIX): planner=sqp_dp_forward planner.horizon_h=6
defaults:
  - override /planner: sqp_dp_forward
planner:
  horizon_h: 6
benchmark:
  config: sqpdpf_ekf
