# @package _global_
# strato matrix configuration 'sqp_ekf' (benchmarks/navigation.py MATRIX): planner=sqp planner.horizon_h=6
defaults:
  - override /planner: sqp
planner:
  horizon_h: 6
benchmark:
  config: sqp_ekf
