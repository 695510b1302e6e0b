# @package _global_
# strato matrix configuration 'dp_ekf' (benchmarks/navigation.py MATRIX): planner=dp12_twr
defaults:
  - override /planner: dp12_twr
benchmark:
  config: dp_ekf
