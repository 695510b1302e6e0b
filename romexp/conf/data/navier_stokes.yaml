# Built-in wind: helically forced 3-D incompressible Navier–Stokes (romexp.data.synthetic).
# The mean wind turns with height (forcing_k turns over the column) and carries eddies whose
# pattern drifts through the box (periodic, ~11.4 days at the defaults; see the class docstring).
# Generated once per parameter set and cached under cache_dir.
_target_: romexp.data.synthetic.NavierStokesSource
# grid (points; even, >= 4) and physical box, periodic in x, y and z. The default grid is
# coarse on purpose: nz = 12 keeps vertical wavenumbers |kz| <= 3, and it is on this grid that
# the flow is a regular drift a 10-mode POD basis captures (with nz = 16 the same physics
# relaxes to steady eddies; on 32x32x16 it is steady or slowly chaotic, see the docstring)
nx: 24
ny: 24
nz: 12
half_width_km: 500.0        # x, y in [-half_width, half_width)
alt_min_km: 15.0            # z in [alt_min, alt_max)
alt_max_km: 30.0
speed_scale_mps: 15.0       # U: u = U * u_hat; time scale T = 2 half_width / (2 pi U) (~2.95 h)
# nondimensional physics on [0, 2pi)^3: force F (sin kz, cos kz, 0), viscosity nu;
# laminar wind F/(nu k^2) U = 30 m/s, Reynolds number F/(nu^2 k^3) = 6.49 (drifting 3-D eddies;
# on the default grid: at 6.25 some seeds settle to steady eddies, from ~6.75 the drift turns
# irregular, from ~7 the flow wanders chaotically and no 10-20-mode POD basis spans the test span)
forcing_k: 2
forcing_amplitude: 1.232
viscosity: 0.154
perturbation: 0.02          # RMS of the seeded random initial perturbation / laminar speed
cfl: 0.5                    # RK4 step safety factor (<= 1.3)
# time spans: spin-up (discarded), train, unsampled gap, test; snapshot every snapshot_dt_min
spinup_h: 480.0             # the drift cycle is reached after ~2 weeks
train_days: 20.0            # ~1.75 drift cycles: the test span lies inside the POD subspace
test_hours: 36.0
gap_h: 24.0
snapshot_dt_min: 60.0
seed: 0                     # the initial perturbation
# identical-twin forecast beside the truth (off: the paper's data; experiment=twin turns it on):
# restarted every forecast_every_h from the truth + a seeded divergence-free perturbation
# (|k| <= forecast_perturbation_kmax, horizontal RMS forecast_init_error_mps) and run with
# relative model errors in viscosity and forcing amplitude; ~+50 % generation time when on
forecast: false
forecast_every_h: 24.0
forecast_init_error_mps: 1.0
forecast_perturbation_kmax: 1
forecast_viscosity_error: 0.0   # nu_forecast = nu (1 + this)
forecast_forcing_error: 0.0     # F_forecast = F (1 + this)
forecast_seed: 1                # seeds the forecast perturbations
cache_dir: ${paths.cache_dir}   # $ROMEXP_CACHE_DIR, else ~/.cache/romexp (docs/paths.md)
use_cache: true
progress: true
