# POD basis + dynamic mode decomposition of the coefficient snapshot pairs (inside segments):
# linear/affine dynamics da/dt = b + L a with L = logm(A) / dt, Q = 0 (romexp.rom.dmd).
_target_: romexp.rom.dmd.DMDModel
n_modes: 10           # POD modes kept (same default as pod_galerkin, so the models compare)
energy: null          # cumulative energy fraction in (0, 1] instead (null = off)
rank: null            # DMD truncation rank (null = all modes: exact DMD)
affine: true          # fit a constant term (a_{k+1} = A a_k + c), i.e. the forcing b
stabilize: true       # clip |eigenvalues of A| <= 1 (and >= exp(-2.5 dt / max_substep_s) for RK4)
max_substep_s: 600.0  # RK4 substep (s); a step dt is split into ceil(dt / max_substep_s)
bound_factor: 3.0     # blow-up guard: |a| is kept below bound_factor * max training |a|
