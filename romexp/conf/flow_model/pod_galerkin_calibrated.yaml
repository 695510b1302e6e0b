# POD–Galerkin operators corrected by least squares against the time derivatives of the
# projected training snapshots, Tikhonov-regularized toward the Galerkin operators
# (romexp.rom.calibrated): keeps the physics where the data say little, follows the data
# where the Galerkin model is biased (open boundaries, guessed eddy viscosity, truncation).
_target_: romexp.rom.calibrated.CalibratedGalerkin
n_modes: 10           # POD modes kept (same default as pod_galerkin, so the models compare)
energy: null          # cumulative energy fraction in (0, 1] instead (null = off)
viscosity_m2ps: null  # prior's viscosity (m2/s): null = dataset attributes, else number or [nu_x, nu_y, nu_z]
# Dimensionless weight of the pull toward the Galerkin operators: one number or a grid
# chosen on held-out forecasts (.inf adds the uncorrected Galerkin model as a candidate).
gamma: [1.0e-6, 1.0e-5, 1.0e-4, 1.0e-3, 1.0e-2, 1.0e-1, 1.0, 10.0, 100.0]
holdout_frac: 0.2     # end fraction of every segment held out to choose gamma from the grid
max_substep_s: 600.0  # RK4 substep (s); a step dt is split into ceil(dt / max_substep_s)
bound_factor: 3.0     # blow-up guard: |a| is kept below bound_factor * max training |a|
