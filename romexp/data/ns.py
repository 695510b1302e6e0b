"""Pseudo-spectral solver of the 3-D incompressible Navier–Stokes equations (nondimensional).

Equations, on the periodic box x̂ = (x̂, ŷ, ẑ) in [0, 2π)^3 (all quantities nondimensional):

    ∂û/∂t̂ + (û·∇)û = −∇p̂ + ν̂ ∇²û + f̂,        ∇·û = 0.

Discretisation
    Fourier–Galerkin on a (nz, ny, nx) grid, velocity stacked as (component, z, y, x) with
    components (u, v, w). The real-to-complex transform ``rfftn`` runs over the trailing
    (z, y, x) axes, so spectral arrays are (component, nz, ny, nx // 2 + 1). Integer
    wavenumbers k = (kx, ky, kz).

    The nonlinear term is evaluated in rotational form, −(û·∇)û = û × ω − ∇(|û|²/2) with
    ω = ∇ × û, pseudo-spectrally (products in physical space) and dealiased by the 2/3 rule:
    only modes with |k_i| < N_i / 3 on every axis are kept (this also drops the Nyquist
    modes). The gradient part is removed by the Leray projection

        P(â)(k) = â − k (k·â) / |k|²        (the k = 0 mode is left untouched),

    which eliminates the pressure. The spectral right-hand side is therefore

        dû/dt = P[ D(û × ω) + f̂ ] − ν̂ |k|² û,

    with D the dealiasing mask. The mean (k = 0) of the nonlinear term vanishes identically
    for periodic fields and is set to zero; a mean force accelerates the mean flow.

Time stepping
    Classical explicit RK4 on the full right-hand side (viscous term included). Every stage
    is projected and dealiased, so a divergence-free, dealiased state stays so to round-off,
    and an exact steady state of the right-hand side (e.g. the laminar helical flow) is an
    exact fixed point of the step. ``cfl_dt`` picks a step inside RK4's stability region.

Everything here is pure numerics: no units, no I/O. The mapping to physical units lives in
``romexp.data.synthetic``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.fft as sfft

_AXES = (-3, -2, -1)


@dataclass(frozen=True, eq=False)
class SpectralGrid:
    """The nondimensional periodic box [0, 2π)^3 sampled on ``shape = (nz, ny, nx)`` points.

    Wavenumber arrays broadcast against spectral fields (nz, ny, nx // 2 + 1).
    """

    shape: tuple[int, int, int]
    kz: np.ndarray
    ky: np.ndarray
    kx: np.ndarray
    k2: np.ndarray
    inv_k2: np.ndarray
    dealias: np.ndarray

    @classmethod
    def create(cls, nz: int, ny: int, nx: int) -> SpectralGrid:
        for name, n in (("nz", nz), ("ny", ny), ("nx", nx)):
            if int(n) != n or n < 4 or n % 2:
                raise ValueError(f"{name}={n!r}: grid sizes must be even integers >= 4")
        nz, ny, nx = int(nz), int(ny), int(nx)
        kz = np.fft.fftfreq(nz, 1.0 / nz)[:, None, None]
        ky = np.fft.fftfreq(ny, 1.0 / ny)[None, :, None]
        kx = np.fft.rfftfreq(nx, 1.0 / nx)[None, None, :]
        k2 = kx**2 + ky**2 + kz**2
        inv_k2 = np.where(k2 > 0, 1.0 / np.where(k2 > 0, k2, 1.0), 0.0)
        dealias = (np.abs(kz) < nz / 3.0) & (np.abs(ky) < ny / 3.0) & (np.abs(kx) < nx / 3.0)
        return cls(shape=(nz, ny, nx), kz=kz, ky=ky, kx=kx, k2=k2, inv_k2=inv_k2, dealias=dealias.astype(float))

    @property
    def spectral_shape(self) -> tuple[int, int, int]:
        nz, ny, nx = self.shape
        return (nz, ny, nx // 2 + 1)

    @property
    def spacing(self) -> tuple[float, float, float]:
        """Grid steps (dz, dy, dx) of the nondimensional box."""
        nz, ny, nx = self.shape
        return (2 * np.pi / nz, 2 * np.pi / ny, 2 * np.pi / nx)

    @property
    def k_max(self) -> tuple[float, float, float]:
        """Largest retained |k| along (z, y, x) after dealiasing."""
        nz, ny, nx = self.shape
        return (float(np.ceil(nz / 3.0) - 1), float(np.ceil(ny / 3.0) - 1), float(np.ceil(nx / 3.0) - 1))

    def coords(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """1-D nondimensional coordinates (ẑ, ŷ, x̂), each 2π j / N."""
        nz, ny, nx = self.shape
        return (2 * np.pi * np.arange(nz) / nz, 2 * np.pi * np.arange(ny) / ny, 2 * np.pi * np.arange(nx) / nx)

    def mesh(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Broadcastable (ẑ, ŷ, x̂) of shapes (nz,1,1), (1,ny,1), (1,1,nx)."""
        z, y, x = self.coords()
        return z[:, None, None], y[None, :, None], x[None, None, :]

    def fft(self, u: np.ndarray) -> np.ndarray:
        """Real fields (..., nz, ny, nx) -> spectral coefficients (..., nz, ny, nx//2+1)."""
        return sfft.rfftn(u, axes=_AXES)

    def ifft(self, uh: np.ndarray) -> np.ndarray:
        """Spectral coefficients -> real fields (..., nz, ny, nx)."""
        return sfft.irfftn(uh, s=self.shape, axes=_AXES)


def make_grid(nx: int, ny: int, nz: int) -> SpectralGrid:
    """The spectral grid of (nz, ny, nx) points (keyword order of the data source)."""
    return SpectralGrid.create(nz, ny, nx)


def project(grid: SpectralGrid, ah: np.ndarray) -> np.ndarray:
    """Leray projection P(â) = â − k (k·â)/|k|² of spectral vectors (3, ...) (new array)."""
    kd = (grid.kx * ah[0] + grid.ky * ah[1] + grid.kz * ah[2]) * grid.inv_k2
    return np.stack([ah[0] - grid.kx * kd, ah[1] - grid.ky * kd, ah[2] - grid.kz * kd])


def prepare(grid: SpectralGrid, u: np.ndarray) -> np.ndarray:
    """Spectral state of physical velocity u (3, nz, ny, nx): dealiased and projected."""
    return project(grid, grid.fft(np.asarray(u, dtype=float)) * grid.dealias)


def divergence(grid: SpectralGrid, uh: np.ndarray, spectral: bool = True) -> np.ndarray:
    """∇·û in physical space (nz, ny, nx); ``uh`` spectral (default) or physical."""
    if not spectral:
        uh = grid.fft(np.asarray(uh, dtype=float))
    d = 1j * (grid.kx * uh[0] + grid.ky * uh[1] + grid.kz * uh[2])
    return grid.ifft(d)


def curl(grid: SpectralGrid, uh: np.ndarray) -> np.ndarray:
    """Spectral vorticity ω̂ = i k × û (3, ...)."""
    return 1j * np.stack(
        [grid.ky * uh[2] - grid.kz * uh[1], grid.kz * uh[0] - grid.kx * uh[2], grid.kx * uh[1] - grid.ky * uh[0]]
    )


def taylor_green(grid: SpectralGrid, amplitude: float = 1.0, kind: str = "2d", plane: str = "xy") -> np.ndarray:
    """Taylor–Green vortex, physical velocity (3, nz, ny, nx).

    ``kind="2d"`` (an exact NS solution): in the plane (a, b) given by ``plane``,
        u_a = A sin a cos b,  u_b = −A cos a sin b,  other component 0;
    its nonlinear term is a pure gradient, so û(t) = û(0) exp(−2 ν̂ t) exactly.
    ``kind="3d"``: u = A sin x cos y cos z, v = −A cos x sin y cos z, w = 0; not an exact
    solution (the nonlinear term transfers energy); at t = 0 its amplitude decays at 3 ν̂
    (energy at 6 ν̂).
    """
    z, y, x = grid.mesh()
    shape = grid.shape
    out = np.zeros((3, *shape))
    if kind == "3d":
        out[0] = amplitude * np.sin(x) * np.cos(y) * np.cos(z)
        out[1] = -amplitude * np.cos(x) * np.sin(y) * np.cos(z)
        return out
    if kind != "2d":
        raise ValueError(f"kind={kind!r}: expected '2d' or '3d'")
    coord = {"x": (0, x), "y": (1, y), "z": (2, z)}
    if len(plane) != 2 or plane[0] == plane[1] or set(plane) - set(coord):
        raise ValueError(f"plane={plane!r}: expected two distinct axes of 'xyz', e.g. 'xy'")
    (ia, a), (ib, b) = coord[plane[0]], coord[plane[1]]
    out[ia] = np.broadcast_to(amplitude * np.sin(a) * np.cos(b), shape)
    out[ib] = np.broadcast_to(-amplitude * np.cos(a) * np.sin(b), shape)
    return out


def helical_forcing(k: int, amplitude: float, grid: SpectralGrid) -> np.ndarray:
    """Helical body force f̂ = F (sin kẑ, cos kẑ, 0), physical (3, nz, ny, nx).

    A Beltrami field (∇ × f̂ = k f̂) and divergence-free; its horizontal direction turns with
    height, one full turn per 2π/k in ẑ. ``k`` must be a positive integer (periodicity)
    resolved by the grid (k < nz/3).
    """
    if int(k) != k or k < 1:
        raise ValueError(f"forcing k={k!r}: must be a positive integer (periodic box)")
    if not k < grid.shape[0] / 3.0:
        raise ValueError(
            f"forcing k={k!r}: must be < nz/3 = {grid.shape[0] / 3.0:.3g} "
            "to survive 2/3 dealiasing; raise nz or lower k"
        )
    z, _, _ = grid.mesh()
    out = np.zeros((3, *grid.shape))
    out[0] = amplitude * np.sin(k * z)
    out[1] = amplitude * np.cos(k * z)
    return out


def helical_laminar(k: int, amplitude: float, viscosity: float, grid: SpectralGrid) -> np.ndarray:
    """The laminar steady state under ``helical_forcing``: (F / (ν̂ k²)) (sin kẑ, cos kẑ, 0).

    It is a Beltrami field (ω = k û) so û × ω = 0 and the forcing balances viscosity exactly.
    """
    return helical_forcing(k, amplitude / (viscosity * k * k), grid)


def ns_rhs(uh: np.ndarray, grid: SpectralGrid, viscosity: float, force_hat: np.ndarray | None = None) -> np.ndarray:
    """dû/dt = P[ D(û × ω) + f̂ ] − ν̂ |k|² û for a spectral state ``uh`` (3, nz, ny, nx//2+1).

    ``uh`` must already be dealiased (states from ``prepare``/``rk4_step`` are); ``force_hat``
    is the spectral force (``grid.fft`` of a physical force), projected here.
    """
    g = grid
    fields = np.empty((6, *uh.shape[1:]), dtype=complex)
    fields[:3] = uh
    fields[3] = 1j * (g.ky * uh[2] - g.kz * uh[1])
    fields[4] = 1j * (g.kz * uh[0] - g.kx * uh[2])
    fields[5] = 1j * (g.kx * uh[1] - g.ky * uh[0])
    u, v, w, ox, oy, oz = sfft.irfftn(fields, s=g.shape, axes=_AXES, overwrite_x=True)
    n = np.empty((3, *g.shape))
    tmp = np.empty(g.shape)
    np.multiply(v, oz, out=n[0])
    n[0] -= np.multiply(w, oy, out=tmp)
    np.multiply(w, ox, out=n[1])
    n[1] -= np.multiply(u, oz, out=tmp)
    np.multiply(u, oy, out=n[2])
    n[2] -= np.multiply(v, ox, out=tmp)
    nh = sfft.rfftn(n, axes=_AXES, overwrite_x=True)
    nh *= g.dealias
    nh[:, 0, 0, 0] = 0.0
    if force_hat is not None:
        nh += force_hat * g.dealias
    kd = (g.kx * nh[0] + g.ky * nh[1] + g.kz * nh[2]) * g.inv_k2
    nh[0] -= g.kx * kd
    nh[1] -= g.ky * kd
    nh[2] -= g.kz * kd
    nh -= (viscosity * g.k2) * uh
    return nh


def rk4_step(
    uh: np.ndarray, dt: float, grid: SpectralGrid, viscosity: float, force_hat: np.ndarray | None = None
) -> np.ndarray:
    """One classical RK4 step of ``ns_rhs`` over dt (nondimensional):
    û_{n+1} = û_n + dt/6 (k1 + 2 k2 + 2 k3 + k4)."""
    k1 = ns_rhs(uh, grid, viscosity, force_hat)
    k2 = ns_rhs(uh + (0.5 * dt) * k1, grid, viscosity, force_hat)
    k3 = ns_rhs(uh + (0.5 * dt) * k2, grid, viscosity, force_hat)
    k4 = ns_rhs(uh + dt * k3, grid, viscosity, force_hat)
    k2 += k3
    k1 += k4
    k1 += 2.0 * k2
    return uh + (dt / 6.0) * k1


def cfl_dt(uh: np.ndarray, grid: SpectralGrid, viscosity: float, cfl: float = 0.5, dt_max: float = np.inf) -> float:
    """A stable RK4 step for the spectral state ``uh``.

    Advective limit: dt · Σ_i max|û_i| / Δ_i ≤ cfl with Δ_i = 2π/N_i (the spectral
    eigenvalue bound dt Σ_i max|û_i| k_max,i then stays below ≈ 2.1 cfl; RK4 is stable on the
    imaginary axis up to 2√2, so cfl ≲ 1.3). Viscous limit: ν̂ |k|²_max dt ≤ 2 (RK4 is stable
    on the negative real axis up to ≈ 2.785).
    """
    u = grid.ifft(uh)
    rate = sum(float(np.max(np.abs(u[i]))) / d for i, d in zip((2, 1, 0), grid.spacing))
    dt_adv = cfl / rate if rate > 0 else np.inf
    kmax2 = float(sum(k * k for k in grid.k_max))
    dt_visc = 2.0 / (viscosity * kmax2) if viscosity > 0 else np.inf
    dt = min(dt_adv, dt_visc, dt_max)
    if not np.isfinite(dt):
        raise ValueError("cfl_dt: zero velocity and zero viscosity; give dt_max")
    return float(dt)


def integrate(
    uh: np.ndarray,
    duration: float,
    grid: SpectralGrid,
    viscosity: float,
    force_hat: np.ndarray | None = None,
    cfl: float = 0.5,
) -> tuple[np.ndarray, int]:
    """Advance ``uh`` by exactly ``duration`` with n equal RK4 steps, n from ``cfl_dt`` at the
    start; returns (state, n). Short durations (a snapshot interval) keep the step adaptive."""
    if duration <= 0:
        return uh, 0
    n = max(1, int(np.ceil(duration / cfl_dt(uh, grid, viscosity, cfl))))
    dt = duration / n
    for _ in range(n):
        uh = rk4_step(uh, dt, grid, viscosity, force_hat)
    return uh, n


def kinetic_energy(grid: SpectralGrid, uh: np.ndarray) -> float:
    """Volume-mean kinetic energy ½⟨|û|²⟩ from spectral coefficients (Parseval)."""
    nz, ny, nx = grid.shape
    w = np.full(grid.spectral_shape[-1], 2.0)
    w[0] = 1.0
    if nx % 2 == 0:
        w[-1] = 1.0
    return float(0.5 * np.sum(w * np.abs(uh) ** 2) / (nz * ny * nx) ** 2)
