# POD basis (method of snapshots) + Galerkin projection of the Navier–Stokes equations:
# da/dt = b + L a + Q(a, a), integrated by RK4 (romexp.rom.galerkin, romexp.rom.quadratic).
_target_: romexp.rom.galerkin.PODGalerkin
# Number of POD modes kept. 10 keeps the EKF state and the r^3 quadratic tensor small
# (1000 entries, sub-millisecond RHS) for real-time MPC while holding most of the
# fluctuation energy of the built-in wind; set null and use `energy` to truncate by energy.
n_modes: 10
# Cumulative energy fraction in (0, 1] to keep instead (null = off). With both set, the
# energy count is capped at n_modes.
energy: null
# Viscosity (m2/s): null = the dataset's viscosity_x/y/z attributes (built-in data);
# a number or [nu_x, nu_y, nu_z] = an eddy viscosity (needed for ERA5, which has none).
viscosity_m2ps: null
max_substep_s: 600.0  # RK4 substep (s); a step dt is split into ceil(dt / max_substep_s)
bound_factor: 3.0     # blow-up guard: |a| is kept below bound_factor * max training |a|
# Memory cap (MB) of the POD fit and the training projections: null holds the snapshots in memory;
# a number streams them block by block from a lazily opened dataset (romexp.rom.pod_stream, docs/cluster.md).
max_memory_mb: null
