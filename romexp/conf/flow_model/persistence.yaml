# Persistence baseline: POD basis, coefficients frozen (b = L = Q = 0, romexp.rom.persistence).
_target_: romexp.rom.persistence.Persistence
n_modes: 10           # POD modes kept (same default as pod_galerkin, so the two compare)
energy: null          # cumulative energy fraction in (0, 1] instead (null = off)
max_substep_s: 600.0  # RK4 substep (s); irrelevant for frozen coefficients
bound_factor: 3.0     # blow-up guard, as in pod_galerkin
