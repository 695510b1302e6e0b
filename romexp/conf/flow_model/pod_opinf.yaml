# POD basis + operator inference: b, L, Q of da/dt = b + L a + Q(a, a) fitted by
# Tikhonov-regularized least squares to the projected snapshots and their time derivatives
# (inside contiguous segments only), integrated by RK4 (romexp.rom.opinf).
_target_: romexp.rom.opinf.OpInf
n_modes: 10           # POD modes kept (same default as pod_galerkin, so the models compare)
energy: null          # cumulative energy fraction in (0, 1] instead (null = off)
# Dimensionless Tikhonov weights (relative to the mean square of each regressor); the one
# whose held-out forecasts are most accurate and stay bounded is chosen, then the operators
# are refitted on all data. One value = no choice. The large end shrinks the operators almost
# to 0 (near persistence, always bounded): the fallback when the data are too few.
regularizers: [1.0e-9, 1.0e-8, 1.0e-7, 1.0e-6, 1.0e-5, 1.0e-4, 1.0e-3, 1.0e-2, 1.0e-1, 1.0, 10.0, 100.0]
holdout_frac: 0.2     # end fraction of every segment held out to choose the regularizer
max_substep_s: 600.0  # RK4 substep (s); a step dt is split into ceil(dt / max_substep_s)
bound_factor: 3.0     # blow-up guard: |a| is kept below bound_factor * max training |a|
