# The forward-DP ceiling: planner=dp_forward planning in the TRUE wind of the test span (as planner=oracle
# and planner=dp_oracle: written exactly on its own POD modes; the estimator's coefficients are ignored).
defaults:
  - dp_forward
  - _self_

wind: truth
