# True field projected on the modes at each step (ceiling for estimation).
_target_: romexp.estimators.oracle.OracleEstimator
