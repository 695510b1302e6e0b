# @package _global_
# strato matrix configuration 'sqp_ekf_x3' (benchmarks/navigation.py MATRIX): planner=sqp planner.horizon_h=6 data.error_scale=3
defaults:
  - override /planner: sqp
planner:
  horizon_h: 6
data:
  error_scale: 3
benchmark:
  config: sqp_ekf_x3
