# @package _global_
# strato matrix configuration 'fdp_oracle_est' (benchmarks/navigation.py MATRIX): estimator=oracle
defaults:
  - override /estimator: oracle
benchmark:
  config: fdp_oracle_est
