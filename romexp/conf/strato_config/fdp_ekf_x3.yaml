# @package _global_
# strato matrix configuration 'fdp_ekf_x3' (benchmarks/navigation.py MATRIX): data.error_scale=3
data:
  error_scale: 3
benchmark:
  config: fdp_ekf_x3
