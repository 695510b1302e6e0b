# @package _global_
# strato matrix configuration 'sqp_oracle_est' (benchmarks/navigation.py MATRIX): planner=sqp planner.horizon_h=6 estimator=oracle
defaults:
  - override /planner: sqp
  - override /estimator: oracle
planner:
  horizon_h: 6
benchmark:
  config: sqp_oracle_est
