"""The built-in flow source: helically forced 3-D Navier–Stokes in physical units, cached.

Flow
    ``romexp.data.ns`` integrates ∂û/∂t̂ + (û·∇)û = −∇p̂ + ν̂∇²û + f̂, ∇·û = 0 on [0, 2π)^3 with
    the helical body force f̂ = F̂ (sin kẑ, cos kẑ, 0). Its laminar state
    (F̂/(ν̂k²)) (sin kẑ, cos kẑ, 0) is a wind whose direction turns with height; above a
    critical Reynolds number F̂/(ν̂²k³) it is unstable and the flow settles into unsteady 3-D
    eddies riding on a weakened, still layered mean wind. The run starts from the laminar
    state plus a small seeded random perturbation, is spun up for ``spinup_h``, then
    sampled every ``snapshot_dt_min`` for ``train_days`` (train), left to run ``gap_h``
    unsampled, and sampled for ``test_hours`` (test).

Physical mapping (exact; ``PhysicalScaling``)
    Box lengths Lx = Ly = 2·half_width, Lz = alt_max − alt_min (m), velocity scale U (m/s),
    time scale T = Lx/(2πU), s_i = L_i/(2π):
        x = −Lx/2 + s_x x̂,  y = −Ly/2 + s_y ŷ,  z = z_min + s_z ẑ,  t = T t̂,
        v_i = (s_i/T) v̂_i          (u = U û, v = U (Ly/Lx) v̂, w = U (Lz/Lx) ŵ),
        f_i = (s_i/T²) f̂_i,  p = (s_x²/T²) p̂.
    The physical field then satisfies exactly
        ∂v/∂t + (v·∇)v = −G∇p + Σ_j ν_j ∂²v/∂x_j² + f,   ∇·v = 0,
    with G = diag(1, (Ly/Lx)², (Lz/Lx)²) and ν_j = ν̂ s_j²/T (m² s-1). In the inner product
    with component weights c_i = 1/G_i = (Lx/L_i)² the pressure term is orthogonal to every
    divergence-free periodic field (Σ_i c_i ∫ G_i ∂_i p φ_i = −∫ p ∇·φ = 0), so a Galerkin
    projection in physical units with ``inner_product_weights`` is consistent.

Identical-twin forecast (``forecast=True``; off by default, the data are then unchanged)
    The way data-assimilation studies make a forecast with a known truth: at every issue
    time (the first snapshot of the train and of the test span, then every
    ``forecast_every_h``) the forecast restarts from the truth plus a seeded random
    divergence-free perturbation (Fourier modes 0 < |k_i| <= ``forecast_perturbation_kmax``,
    horizontal RMS ``forecast_init_error_mps``), and is run by the same solver with model error:
    ν̂_f = ν̂ (1 + ``forecast_viscosity_error``), F̂_f = F̂ (1 + ``forecast_forcing_error``). So its
    error is the perturbation at lead 0 and grows with lead time, then resets at the next issue.
    The datasets then carry ``forecast_u/v/w`` and the coordinate ``forecast_issue`` (s, the
    span's time origin) of ``romexp.data.contract``; the twin settings enter the cache key.
    Cost: the forecast runs over the train and test spans only (~+50 % at the defaults).

Cache
    ``load()`` keeps the generated datasets in one netCDF file (groups ``train``, ``test``)
    under ``cache_dir``, named by a hash of every number-affecting parameter and
    ``CODE_VERSION``. Files are written atomically (temp file + ``os.replace``) and carry a
    SHA-256 checksum of their arrays; a file that cannot be read, whose key or checksum does
    not match, or that fails ``validate_dataset`` is regenerated. Data are stored as
    float64: the fields are divergence-free and satisfy the equations above to round-off,
    and float32 would inject ~1e-7 relative non-solenoidal noise into the Galerkin terms
    for a saving (~40 MB at the defaults) that does not matter.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

from romexp.console import Progress
from romexp.conventions import HOUR, KM, MINUTE
from romexp.data import ns
from romexp.data.contract import FlowData, validate_dataset
from romexp.paths import cache_dir as default_cache_dir

log = logging.getLogger(__name__)

CODE_VERSION = "navier_stokes-1"
"""Bump when a change alters the generated numbers; it is part of the cache key."""

DAY = 24 * HOUR
_MAX_CFL = 1.3


@dataclass(frozen=True)
class PhysicalScaling:
    """Exact map between the nondimensional box [0, 2π)^3 and physical units.

    ``Lx, Ly, Lz`` box lengths (m); ``U`` velocity scale (m/s); ``x0, y0, z0`` the physical
    position (m) of x̂ = ŷ = ẑ = 0. See the module docstring for the equations.
    """

    Lx: float
    Ly: float
    Lz: float
    U: float
    x0: float = 0.0
    y0: float = 0.0
    z0: float = 0.0

    @property
    def lengths(self) -> np.ndarray:
        """(Lx, Ly, Lz) in m, in component order (u, v, w)."""
        return np.array([self.Lx, self.Ly, self.Lz], dtype=float)

    @property
    def T(self) -> float:
        """Time scale (s): T = Lx/(2πU)."""
        return self.Lx / (2 * np.pi * self.U)

    @property
    def velocity_factors(self) -> np.ndarray:
        """v_i / v̂_i = L_i/(2πT) (m/s), per component (u, v, w)."""
        return self.lengths / (2 * np.pi * self.T)

    @property
    def force_factors(self) -> np.ndarray:
        """f_i / f̂_i = L_i/(2πT²) (m s-2), per component."""
        return self.lengths / (2 * np.pi * self.T**2)

    @property
    def pressure_factor(self) -> float:
        """p / p̂ = (Lx/(2πT))² (m² s-2), with the pressure term −G∇p."""
        return (self.Lx / (2 * np.pi * self.T)) ** 2

    @property
    def metric(self) -> np.ndarray:
        """G = diag(1, (Ly/Lx)², (Lz/Lx)²) of the pressure term −G∇p, as a vector."""
        return (self.lengths / self.Lx) ** 2

    @property
    def inner_product_weights(self) -> np.ndarray:
        """c_i = 1/G_i = (Lx/L_i)²: weights that make −G∇p orthogonal to div-free fields."""
        return (self.Lx / self.lengths) ** 2

    def viscosities(self, viscosity: float) -> np.ndarray:
        """(ν_x, ν_y, ν_z) = ν̂ L_j²/(4π²T) in m² s-1 for the nondimensional ν̂."""
        return viscosity * self.lengths**2 / (4 * np.pi**2 * self.T)

    def coords(self, grid: ns.SpectralGrid) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Physical (x, y, z) coordinates (m) of the grid points."""
        zh, yh, xh = grid.coords()
        s = self.lengths / (2 * np.pi)
        return self.x0 + s[0] * xh, self.y0 + s[1] * yh, self.z0 + s[2] * zh

    def velocity_to_physical(self, uhat: np.ndarray) -> np.ndarray:
        """Nondimensional velocity (..., 3, z, y, x) -> m/s."""
        return np.asarray(uhat) * self.velocity_factors[:, None, None, None]

    def velocity_to_nondim(self, v: np.ndarray) -> np.ndarray:
        """Velocity in m/s (..., 3, z, y, x) -> nondimensional."""
        return np.asarray(v) / self.velocity_factors[:, None, None, None]

    def force_to_physical(self, fhat: np.ndarray) -> np.ndarray:
        """Nondimensional force (..., 3, z, y, x) -> m s-2."""
        return np.asarray(fhat) * self.force_factors[:, None, None, None]

    def time_to_nondim(self, t_s: float) -> float:
        return t_s / self.T


def _is_int(x) -> bool:
    return isinstance(x, (int, np.integer)) and not isinstance(x, bool)


def _bad(name: str, value, allowed: str) -> ValueError:
    return ValueError(f"NavierStokesSource: {name}={value!r} is not allowed; {allowed}")


@dataclass
class NavierStokesSource:
    """Helically forced Navier–Stokes flow in a stratosphere-like periodic box (``FlowSource``).

    Grid and box: ``nx``, ``ny``, ``nz`` points (even, >= 4) on x ∈ [−half_width, half_width),
    y likewise, z ∈ [alt_min, alt_max) (periodic in all three axes). ``speed_scale_mps`` is U.
    Nondimensional physics: ``forcing_k`` (integer vertical wavenumber of the helical force,
    i.e. ``forcing_k`` full turns of the wind direction over the column), ``forcing_amplitude``
    F̂, ``viscosity`` ν̂; the laminar wind speed is F̂/(ν̂ k²)·U and the Reynolds number
    F̂/(ν̂² k³). ``perturbation``: RMS of the seeded random initial perturbation, relative to
    the laminar speed. ``cfl``: RK4 step safety factor (see ``ns.cfl_dt``).
    Time spans: ``spinup_h`` discarded, ``train_days`` sampled, ``gap_h`` skipped,
    ``test_hours`` sampled, every ``snapshot_dt_min``. ``forecast`` and ``forecast_*``: the
    identical-twin forecast (module docstring; ``forecast_seed`` seeds its perturbations).
    ``cache_dir``: where generated data are kept (None: the user cache directory, ``romexp.paths``;
    ``use_cache=False`` neither reads nor writes).
    ``progress``: a tqdm bar in a terminal, a line every 30 s in a log (``romexp.console``).

    The defaults (Re = 6.49, laminar wind 2 U = 30 m/s, 24×24×12 grid) give, after 20 days
    of spin-up, a time-periodic flow: a layered mean wind of ≈ 15.5 m/s at every level whose
    direction turns twice over the column, and eddies (≈ 8 m/s RMS about the layer mean; ~40 %
    of their energy in columnar kz = 0 structures, the rest at kz = 2; w ≈ 0.17 m/s RMS)
    whose pattern drifts through the box with a period of ≈ 11.4 days (274 h), i.e. changes
    of ≈ 0.15 m/s RMS over 1 h and ≈ 3 m/s over 24 h; speeds ≈ 5–33 m/s (measured on seed 0).
    The 20 training days hold ≈ 1.75 cycles, so the test span lies inside the POD subspace:
    10 modes leave a lead-0 error of ≈ 0.3 m/s, and POD–Galerkin forecasts stay at that floor
    for hours while persistence grows to ≈ 0.5 m/s at 3 h and ≈ 1.5 m/s at 12 h.

    Why this regime (measured with ``forecast_skill``, 10 and 20 modes, train spans of 5–60
    days). Where the flow is irregular (on the default grid from Re ≈ 6.75; on 32×32×16 at
    Re 7.25–12, including the former default Re = 8.3) it wanders slowly between eddy patterns
    (1-h changes of only 0.04–0.5 m/s, 24-h changes comparable to the eddies) that the
    training snapshots do not span: the lead-0 error is 0.6–6 m/s, several times the 1–3 h
    change, and no POD model improves on persistence at 1–3 h by more than a few per cent.
    On 32×32×16 the flow is steady at Re ≤ 6.5 and relaxes over weeks at Re ≈ 7 (no regular
    unsteady regime among Re = 6, 6.5, 7, 7.25, 7.5, 8). The regular drift needs the coarse
    vertical grid: the flow settles into fields of period Lz/2 in z (odd kz decay), of which
    nz = 12 keeps kz = 0 and 2; with nz = 16 (kz = 4 kept) the default physics relaxes to
    steady eddies. On the default grid the drift is periodic at Re ≈ 6–6.5 (at 6.25 seeds 1
    and 2 settle to steady eddies instead; at 6.5 seeds 0–3 all drift, seed 1 with a slow
    modulation that doubles the lead-0 error). forcing_k = 1 stayed laminar at Re = 15–45.
    """

    nx: int = 24
    ny: int = 24
    nz: int = 12
    half_width_km: float = 500.0
    alt_min_km: float = 15.0
    alt_max_km: float = 30.0
    speed_scale_mps: float = 15.0
    forcing_k: int = 2
    forcing_amplitude: float = 1.232
    viscosity: float = 0.154
    perturbation: float = 0.02
    spinup_h: float = 480.0
    train_days: float = 20.0
    test_hours: float = 36.0
    gap_h: float = 24.0
    snapshot_dt_min: float = 60.0
    cfl: float = 0.5
    seed: int = 0
    forecast: bool = False
    forecast_every_h: float = 24.0
    forecast_init_error_mps: float = 1.0
    forecast_perturbation_kmax: int = 1
    forecast_viscosity_error: float = 0.0
    forecast_forcing_error: float = 0.0
    forecast_seed: int = 1
    cache_dir: str | None = None  # None: romexp.paths.cache_dir() ($ROMEXP_CACHE_DIR, else ~/.cache/romexp)
    use_cache: bool = True
    progress: bool = True

    # ------------------------------------------------------------------ parameters
    def validate(self) -> None:
        """Raise ``ValueError`` naming the first parameter that is out of range."""
        for name in ("nx", "ny", "nz"):
            n = getattr(self, name)
            if not _is_int(n) or n < 4 or n % 2:
                raise _bad(name, n, "grid sizes must be even integers >= 4")

        def real(name: str, cond, allowed: str) -> float:
            v = getattr(self, name)
            try:
                x = float(v)
            except (TypeError, ValueError):
                raise _bad(name, v, "expected a number") from None
            if isinstance(v, bool) or not math.isfinite(x) or not cond(x):
                raise _bad(name, v, allowed)
            return x

        pos = (lambda x: x > 0, "must be a finite number > 0")
        nonneg = (lambda x: x >= 0, "must be a finite number >= 0")
        real("half_width_km", *pos)
        zmin = real("alt_min_km", lambda x: True, "must be a finite number")
        real("alt_max_km", lambda x: x > zmin, f"must be > alt_min_km = {zmin!r}")
        real("speed_scale_mps", *pos)
        real("viscosity", *pos)
        real("forcing_amplitude", *nonneg)
        real("perturbation", *nonneg)
        real("spinup_h", *nonneg)
        real("gap_h", *nonneg)
        real("cfl", lambda x: 0 < x <= _MAX_CFL, f"must be in (0, {_MAX_CFL}] (RK4 stability)")
        k = self.forcing_k
        if not _is_int(k) or k < 1 or not k < self.nz / 3:
            raise _bad(
                "forcing_k",
                k,
                f"must be an integer with 1 <= k < nz/3 = {self.nz / 3:.3g} (periodic and kept by 2/3 dealiasing)",
            )
        dt = real("snapshot_dt_min", *pos) * MINUTE
        for name, unit in (("train_days", DAY), ("test_hours", HOUR)):
            span = real(name, *pos) * unit
            n = round(span / dt)
            if n < 1 or abs(n * dt - span) > 1e-6 * span:
                raise _bad(
                    name,
                    getattr(self, name),
                    f"must be a positive whole multiple of snapshot_dt_min = {self.snapshot_dt_min!r} min",
                )
        if not _is_int(self.seed):
            raise _bad("seed", self.seed, "must be an integer")
        if not isinstance(self.forecast, bool):
            raise _bad("forecast", self.forecast, "must be true or false")
        if self.forecast:
            every = real("forecast_every_h", *pos) * HOUR
            n = round(every / dt)
            if n < 1 or abs(n * dt - every) > 1e-6 * every:
                raise _bad(
                    "forecast_every_h",
                    self.forecast_every_h,
                    f"must be a positive whole multiple of snapshot_dt_min = {self.snapshot_dt_min!r} min",
                )
            real("forecast_init_error_mps", *nonneg)
            for name in ("forecast_viscosity_error", "forecast_forcing_error"):
                real(name, lambda x: x > -1, "must be a relative error > -1 (e.g. 0.05 for +5 %)")
            km = self.forecast_perturbation_kmax
            if not _is_int(km) or km < 1:
                raise _bad("forecast_perturbation_kmax", km, "must be an integer >= 1")
            if not _is_int(self.forecast_seed):
                raise _bad("forecast_seed", self.forecast_seed, "must be an integer")

    def numeric_params(self) -> dict:
        """Every parameter that affects the generated numbers, normalised (the cache key input)."""
        ints = ("nx", "ny", "nz", "forcing_k", "seed")
        floats = (
            "half_width_km",
            "alt_min_km",
            "alt_max_km",
            "speed_scale_mps",
            "forcing_amplitude",
            "viscosity",
            "perturbation",
            "spinup_h",
            "train_days",
            "test_hours",
            "gap_h",
            "snapshot_dt_min",
            "cfl",
        )
        out: dict[str, int | float] = {n: int(getattr(self, n)) for n in ints}
        out.update({n: float(getattr(self, n)) for n in floats})
        if self.forecast:  # absent when off, so the default data keep their cache key
            out["forecast"] = 1
            out.update({n: int(getattr(self, n)) for n in ("forecast_perturbation_kmax", "forecast_seed")})
            out.update(
                {
                    n: float(getattr(self, n))
                    for n in (
                        "forecast_every_h",
                        "forecast_init_error_mps",
                        "forecast_viscosity_error",
                        "forecast_forcing_error",
                    )
                }
            )
        return out

    def cache_key(self) -> str:
        blob = json.dumps({"code_version": CODE_VERSION, **self.numeric_params()}, sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:20]

    def cache_path(self) -> Path:
        root = self.cache_dir if self.cache_dir not in (None, "") else default_cache_dir()
        return Path(os.path.expanduser(str(root))) / f"navier_stokes_{self.cache_key()}.nc"

    def scaling(self) -> PhysicalScaling:
        L = 2 * float(self.half_width_km) * KM
        return PhysicalScaling(
            Lx=L,
            Ly=L,
            Lz=(float(self.alt_max_km) - float(self.alt_min_km)) * KM,
            U=float(self.speed_scale_mps),
            x0=-L / 2,
            y0=-L / 2,
            z0=float(self.alt_min_km) * KM,
        )

    def spectral_grid(self) -> ns.SpectralGrid:
        return ns.make_grid(self.nx, self.ny, self.nz)

    # ------------------------------------------------------------------ public
    def load(self) -> FlowData:
        """Train and test datasets, from the cache when a valid file exists, else generated."""
        self.validate()
        if not self.use_cache:
            return self.generate()
        path = self.cache_path()
        if path.exists():
            try:
                data = _read(path, self.cache_key())
                log.info("navier_stokes: cache hit %s", path)
                return data
            except Exception as exc:  # unreadable, truncated, stale or invalid: regenerate
                log.warning(
                    "navier_stokes: cache file %s is unusable (%s: %s); regenerating", path, type(exc).__name__, exc
                )
        data = self.generate()
        try:
            _write_atomic(path, data)
        except OSError as exc:  # read-only or full disk: still deliver the data
            log.warning("navier_stokes: could not write the cache file %s (%s); continuing without it", path, exc)
            return data
        return _read(path, self.cache_key())

    def generate(self) -> FlowData:
        """Run the simulation (no cache) and return the train and test datasets."""
        self.validate()
        grid = self.spectral_grid()
        sc = self.scaling()
        k, nu = int(self.forcing_k), float(self.viscosity)
        F = float(self.forcing_amplitude)
        laminar_speed = F / (nu * k * k)

        force = ns.helical_forcing(k, F, grid)
        force_hat = ns.project(grid, grid.fft(force) * grid.dealias)
        force = grid.ifft(force_hat)

        rng = np.random.default_rng(int(self.seed))
        noise = ns.prepare(grid, rng.standard_normal((3, *grid.shape)))
        rms = math.sqrt(2 * ns.kinetic_energy(grid, noise))
        scale = float(self.perturbation) * max(laminar_speed, 1e-12) / rms if rms > 0 else 0.0
        uh = ns.prepare(grid, ns.helical_laminar(k, F, nu, grid)) + scale * noise

        dt_s = float(self.snapshot_dt_min) * MINUTE
        n_train = round(float(self.train_days) * DAY / dt_s)
        n_test = round(float(self.test_hours) * HOUR / dt_s)
        spin_s, gap_s = float(self.spinup_h) * HOUR, float(self.gap_h) * HOUR

        def chunks(total_s: float) -> list[float]:
            n = math.floor(total_s / dt_s + 1e-9)
            rest = total_s - n * dt_s
            return [dt_s] * n + ([rest] if rest > 1e-9 * dt_s else [])

        plan = (
            [("spinup", d) for d in chunks(spin_s)]
            + [("train", dt_s)] * n_train
            + [("gap", d) for d in chunks(gap_s)]
            + [("test", dt_s)] * n_test
        )
        snaps: dict[str, list[np.ndarray]] = {"train": [], "test": []}
        starts: dict[str, float] = {}
        t_s, steps = 0.0, 0
        cfl = float(self.cfl)
        twin = _Twin(self, grid, sc, force, dt_s) if self.forecast else None
        bar = Progress(len(plan), "navier_stokes data", "chunk", enabled=self.progress)  # bar or log lines
        try:
            prev = None
            for phase, dur in plan:
                if phase in snaps and phase != prev:
                    starts[phase] = t_s
                    snaps[phase].append(grid.ifft(uh))
                    if twin:
                        twin.sample(phase, uh, 0)
                uh, n = ns.integrate(uh, dur / sc.T, grid, nu, force_hat, cfl)
                steps += n
                t_s += dur
                if phase in snaps:
                    snaps[phase].append(grid.ifft(uh))
                    if twin:
                        twin.advance(dur / sc.T, cfl)
                        twin.sample(phase, uh, len(snaps[phase]) - 1)
                if not np.all(np.isfinite(uh)):
                    raise FloatingPointError(
                        f"navier_stokes: the simulation blew up at t = {t_s:.0f} s; lower cfl or raise viscosity"
                    )
                prev = phase
                bar.update(1)
                bar.set_postfix(phase=phase, steps=steps, refresh=False)
        finally:
            bar.close()

        x, y, z = sc.coords(grid)
        nu_phys = sc.viscosities(nu)
        attrs = {
            "source": "navier_stokes",
            "periodic": "x y z",
            "viscosity_x": float(nu_phys[0]),
            "viscosity_y": float(nu_phys[1]),
            "viscosity_z": float(nu_phys[2]),
            "inner_product_weights": [float(c) for c in sc.inner_product_weights],
            "code_version": CODE_VERSION,
            "cache_key": self.cache_key(),
            "ns_viscosity": nu,
            "ns_forcing_k": k,
            "ns_forcing_amplitude": F,
            "ns_reynolds_number": float(F / (nu**2 * k**3)),
            "ns_time_scale_s": sc.T,
            "ns_rk4_steps": int(steps),
            "length_scales_m": [float(v) for v in sc.lengths],
            "laminar_speed_mps": float(laminar_speed * sc.U),
            **{f"param_{n}": v for n, v in self.numeric_params().items()},
        }
        force_phys = sc.force_to_physical(force)

        def build(phase: str) -> xr.Dataset:
            vel = sc.velocity_to_physical(np.stack(snaps[phase]))  # (t, 3, z, y, x)
            n = vel.shape[0]
            vdims = ("time", "z", "y", "x")
            data: dict[str, tuple[tuple[str, ...], np.ndarray, dict[str, str]]] = {
                c: (vdims, vel[:, i], {"units": "m s-1"}) for i, c in enumerate(("u", "v", "w"))
            }
            data.update(
                {
                    f"force_{c}": (("z", "y", "x"), force_phys[i], {"units": "m s-2"})
                    for i, c in enumerate(("u", "v", "w"))
                }
            )
            t_off = starts[phase]
            extra = {}
            if twin:
                fc = sc.velocity_to_physical(np.stack(twin.snaps[phase]))
                data.update(
                    {f"forecast_{c}": (vdims, fc[:, i], {"units": "m s-1"}) for i, c in enumerate(("u", "v", "w"))}
                )
                extra = {"forecast_issue": ("time", np.asarray(twin.issue[phase]) * dt_s, {"units": "s"})}
            ds = xr.Dataset(
                data,
                coords={
                    **extra,
                    "time": ("time", np.arange(n) * dt_s, {"units": "s"}),
                    "z": ("z", z, {"units": "m"}),
                    "y": ("y", y, {"units": "m"}),
                    "x": ("x", x, {"units": "m"}),
                },
                attrs={
                    **attrs,
                    "span": phase,
                    "t_offset_s": float(t_off),
                    "t0": f"navier_stokes simulation start + {t_off / HOUR:g} h",
                },
            )
            if twin:
                ds.attrs.update(twin.attrs())
            ds.attrs["checksum"] = _checksum(ds)
            return validate_dataset(ds, name=f"navier_stokes {phase}")

        return FlowData(train=build("train"), test=build("test"))


class _Twin:
    """The identical-twin forecast run beside the truth (module docstring), sampled per snapshot."""

    def __init__(
        self, src: NavierStokesSource, grid: ns.SpectralGrid, sc: PhysicalScaling, force: np.ndarray, dt_s: float
    ):
        self.grid, self.src = grid, src
        self.nu = float(src.viscosity) * (1.0 + float(src.forecast_viscosity_error))
        self.force_hat = ns.project(grid, grid.fft(force * (1.0 + float(src.forecast_forcing_error))) * grid.dealias)
        self.every = round(float(src.forecast_every_h) * HOUR / dt_s)
        self.rng = np.random.default_rng((int(src.seed), int(src.forecast_seed), 24))
        km = int(src.forecast_perturbation_kmax)
        self.mask = ((np.abs(grid.kz) <= km) & (np.abs(grid.ky) <= km) & (np.abs(grid.kx) <= km)).astype(float)
        self.mask[0, 0, 0] = 0.0  # no uniform offset: the domain-mean wind is conserved, never an error
        self.amp, self.vf = float(src.forecast_init_error_mps), sc.velocity_factors
        self.uf: np.ndarray | None = None
        self.snaps: dict[str, list[np.ndarray]] = {"train": [], "test": []}
        self.issue: dict[str, list[int]] = {"train": [], "test": []}
        self.steps = 0

    def _perturbation(self) -> np.ndarray:
        """Spectral divergence-free noise on |k_i| <= kmax with horizontal RMS ``amp`` (m/s)."""
        ph = ns.prepare(self.grid, self.rng.standard_normal((3, *self.grid.shape))) * self.mask
        p = self.grid.ifft(ph)
        rms = math.sqrt(float(np.mean((self.vf[0] * p[0]) ** 2 + (self.vf[1] * p[1]) ** 2)) / 2.0)
        return ph * (self.amp / rms) if rms > 0 else ph * 0.0

    def sample(self, phase: str, uh: np.ndarray, index: int) -> None:
        """Record the forecast at snapshot ``index`` of ``phase``; issue a new one on schedule."""
        if index % self.every == 0:
            self.uf = uh + self._perturbation()
            self.issue[phase].append(index)
        else:
            self.issue[phase].append(self.issue[phase][-1])
        assert self.uf is not None  # index 0 always issues (0 % every == 0)
        self.snaps[phase].append(self.grid.ifft(self.uf))

    def advance(self, duration: float, cfl: float) -> None:
        assert self.uf is not None, "sample() issues the first forecast before advance()"
        self.uf, n = ns.integrate(self.uf, duration, self.grid, self.nu, self.force_hat, cfl)
        self.steps += n
        if not np.all(np.isfinite(self.uf)):
            raise FloatingPointError(
                "navier_stokes: the twin forecast blew up; lower cfl or the forecast_*_error settings"
            )

    def attrs(self) -> dict:
        s = self.src
        return {
            "forecast_issue_time": 0.0,
            "forecast_kind": "identical twin",
            "forecast_every_h": float(s.forecast_every_h),
            "forecast_init_error_mps": float(s.forecast_init_error_mps),
            "forecast_viscosity_error": float(s.forecast_viscosity_error),
            "forecast_forcing_error": float(s.forecast_forcing_error),
            "forecast_rk4_steps": int(self.steps),
        }


# ---------------------------------------------------------------------- cache I/O
_CHECKED = ("u", "v", "w", "force_u", "force_v", "force_w", "time", "z", "y", "x")
_FORECAST_CHECKED = ("forecast_u", "forecast_v", "forecast_w", "forecast_issue")


def _checksum(ds: xr.Dataset) -> str:
    h = hashlib.sha256()
    for name in _CHECKED + tuple(n for n in _FORECAST_CHECKED if n in ds.variables):
        a = np.ascontiguousarray(np.asarray(ds[name].values, dtype="<f8"))
        h.update(name.encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _write_atomic(path: Path, data: FlowData) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        enc = {
            v: {"dtype": "float64"}
            for v in ("u", "v", "w", "force_u", "force_v", "force_w", "forecast_u", "forecast_v", "forecast_w")
            if v in data.train.variables
        }
        data.train.to_netcdf(tmp, mode="w", group="train", engine="netcdf4", encoding=enc)
        data.test.to_netcdf(tmp, mode="a", group="test", engine="netcdf4", encoding=enc)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; a cache is meant to be shared
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def _read_group(path: Path, group: str, key: str) -> xr.Dataset:
    with xr.open_dataset(path, group=group, engine="netcdf4") as ds:
        ds = ds.load()
    if ds.attrs.get("cache_key") != key:
        raise ValueError(f"group '{group}' has cache_key {ds.attrs.get('cache_key')!r}, expected {key!r}")
    if ds.attrs.get("checksum") != _checksum(ds):
        raise ValueError(f"group '{group}' fails its checksum (corrupt file)")
    ds.attrs["inner_product_weights"] = [float(c) for c in np.atleast_1d(ds.attrs["inner_product_weights"])]
    ds.attrs["length_scales_m"] = [float(c) for c in np.atleast_1d(ds.attrs["length_scales_m"])]
    return validate_dataset(ds, name=f"navier_stokes cache {path.name}:{group}")


def _read(path: Path, key: str) -> FlowData:
    return FlowData(train=_read_group(path, "train", key), test=_read_group(path, "test", key))
