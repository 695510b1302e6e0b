# @package _global_
# strato matrix configuration 'sqp_gp' (benchmarks/navigation.py MATRIX): planner=sqp planner.horizon_h=6 estimator=gp
defaults:
  - override /planner: sqp
  - override /estimator: gp
planner:
  horizon_h: 6
benchmark:
  config: sqp_gp
