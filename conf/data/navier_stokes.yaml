# Built-in wind: helically forced 3-D incompressible Navier–Stokes (romexp.data.synthetic).
# The mean wind turns with height (forcing_k turns over the column) and carries unsteady eddies.
# Generated once per parameter set and cached under cache_dir (~1 min at the defaults).
_target_: romexp.data.synthetic.NavierStokesSource
# grid (points; even, >= 4) and physical box, periodic in x, y and z
nx: 32
ny: 32
nz: 16
half_width_km: 500.0        # x, y in [-half_width, half_width)
alt_min_km: 15.0            # z in [alt_min, alt_max)
alt_max_km: 30.0
speed_scale_mps: 15.0       # U: u = U * u_hat; time scale T = 2 half_width / (2 pi U) (~2.95 h)
# nondimensional physics on [0, 2pi)^3: force F (sin kz, cos kz, 0), viscosity nu;
# laminar wind F/(nu k^2) U = 30 m/s, Reynolds number F/(nu^2 k^3) = 8.3 (unsteady 3-D eddies)
forcing_k: 2
forcing_amplitude: 0.96
viscosity: 0.12
perturbation: 0.02          # RMS of the seeded random initial perturbation / laminar speed
cfl: 0.5                    # RK4 step safety factor (<= 1.3)
# time spans: spin-up (discarded), train, unsampled gap, test; snapshot every snapshot_dt_min
spinup_h: 240.0
train_days: 5.0
test_hours: 36.0
gap_h: 24.0
snapshot_dt_min: 60.0
seed: 0                     # the initial perturbation
cache_dir: ${oc.env:ROMEXP_CACHE_DIR,outputs/cache}
use_cache: true
progress: true
