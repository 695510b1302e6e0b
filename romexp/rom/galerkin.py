"""POD–Galerkin projection of the incompressible Navier–Stokes equations (paper eqs. Coeff_dyn, ROMDyn).

Equations (SI units, anisotropic viscosity as the built-in generator uses):
    dv/dt = -(v . grad) v + D v + f - G grad p,     D = nu_x d2/dx2 + nu_y d2/dy2 + nu_z d2/dz2
with a steady body force f (m s-2, the dataset's ``force_*`` variables, zero when absent) and
G a constant diagonal metric (identity for physical data; diag(1, (Ly/Lx)^2, (Lz/Lx)^2) for
the built-in generator's anisotropically rescaled fields, see ``romexp.data.synthetic``).

Substituting v = ubar + sum_i a_i phi_i and projecting on phi_k with the basis inner product
<., .> (``romexp.rom.basis``; modes orthonormal) gives da/dt = b + L a + Q(a, a) with

    b_k     = < -(ubar . grad) ubar + D ubar + f, phi_k >                          (m s-2)
    L_kj    = < -(ubar . grad) phi_j - (phi_j . grad) ubar + D phi_j, phi_k >       (1/s)
    Q_kij   = < -(phi_i . grad) phi_j, phi_k >,   Q(a, a)_k = sum_ij Q_kij a_i a_j  (1/m)

(the paper's ROMDyn is the special case ubar = 0, f = 0, isotropic nu).

Pressure. The term <G grad p, phi_k> is dropped. It is exactly zero when, on every axis,
the domain is periodic (or phi_k . n = 0 on the boundary) and the modes are divergence free
in the sense the component weights make the integration by parts work: sum_c w_c G_cc phi_c
d_c p must integrate to -p div(phi) = 0, i.e. the weights are w_c = 1 / G_cc up to a
common factor. The built-in generator is periodic in x, y, z and sets
``inner_product_weights`` = (Lx/L_i)^2 = 1/G_ii for that reason, so dropping it is exact
there up to the discretization (with unit weights instead, the Galerkin RHS of that data is
off by more than 100 %; see tests/rom/test_galerkin.py). On a non-periodic domain (ERA5
boxes, open lateral and top/bottom boundaries) the boundary flux integral of p phi_k . n does
not vanish in general: the ROM then assumes it is negligible (the paper's closed-domain
assumption phi_k = 0 on the boundary), an approximation a calibrated model can correct.

Layerwise data. If the basis has no 'w' component, the advecting velocity has w = 0: the
advection is horizontal, (v . grad) = u d/dx + v d/dy, applied to u and v; the vertical
viscous term nu_z d2/dz2 is kept. The dropped pressure term then also assumes the horizontal
modes are (nearly) divergence free layer by layer, which real layered winds only approximate.

Derivatives come from ``Grid.diff``: spectral on periodic uniform axes, second-order
non-uniform finite differences otherwise; the projections use the basis quadrature.

Cost. The gradients of ubar and of every mode are computed once, (r + 1) x n_comp x 3 fields;
the quadratic tensor is then one (r x n_comp N) by (n_comp N x (r + 1)) matrix product per
advecting field, where N is the number of grid points; ubar is treated as an extra
"mode 0" so b and the mean terms of L come out of the same products.
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence

import numpy as np
import xarray as xr

from romexp.conventions import COMPONENTS
from romexp.data.contract import stack_velocity
from romexp.rom.basis import ModalBasis
from romexp.rom.params import check_integration, check_truncation
from romexp.rom.pod import pod_from_dataset
from romexp.rom.quadratic import QuadraticROM

DIMS_XYZ = ("x", "y", "z")


def _viscosity_triplet(viscosity, name: str = "viscosity") -> np.ndarray:
    if isinstance(viscosity, numbers.Real) and not isinstance(viscosity, bool):
        nu = np.full(3, float(viscosity))
    else:
        try:
            nu = np.asarray(list(viscosity), dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise ValueError(f"{name}={viscosity!r} must be a number or (nu_x, nu_y, nu_z) in m2/s") from None
        if nu.size != 3:
            raise ValueError(f"{name}={list(nu)} must be a number or 3 values (nu_x, nu_y, nu_z) in m2/s")
    if not np.all(np.isfinite(nu)) or np.any(nu < 0):
        raise ValueError(f"{name}={nu.tolist()} must be finite and >= 0 (m2/s)")
    return nu


def advecting_velocity(fields: np.ndarray, components: Sequence[str]) -> np.ndarray:
    """The (u, v, w) advecting velocity of fields (..., n_comp, z, y, x); w = 0 when absent."""
    f = np.asarray(fields)
    out = np.zeros(f.shape[:-4] + (3,) + f.shape[-3:])
    for d, c in enumerate(COMPONENTS):
        if c in components:
            out[..., d, :, :, :] = f[..., components.index(c), :, :, :]
    return out


def gradients(basis: ModalBasis, fields: np.ndarray) -> np.ndarray:
    """d f_c / d x_d of fields (..., n_comp, z, y, x): (..., n_comp, 3, z, y, x), d over (x, y, z)."""
    g = basis.grid
    return np.stack([g.diff(fields, d) for d in DIMS_XYZ], axis=-4)


def viscous_term(basis: ModalBasis, fields: np.ndarray, viscosity) -> np.ndarray:
    """D f = sum_d nu_d d2 f / d x_d2 of fields (..., n_comp, z, y, x)."""
    nu = _viscosity_triplet(viscosity)
    out = np.zeros_like(np.asarray(fields, dtype=float))
    for d, n in zip(DIMS_XYZ, nu):
        if n != 0.0:
            out += n * basis.grid.diff(fields, d, order=2)
    return out


def advection_term(basis: ModalBasis, carrier: np.ndarray, fields: np.ndarray) -> np.ndarray:
    """(c . grad) f for a carrier field c and fields f, both (n_comp, z, y, x) in the basis components."""
    A = advecting_velocity(carrier, basis.components)
    G = gradients(basis, fields)
    return np.einsum("dzyx,cdzyx->czyx", A, G)


def ns_rhs_field(basis: ModalBasis, v: np.ndarray, viscosity, force: np.ndarray | None = None) -> np.ndarray:
    """-(v . grad) v + D v + f of one velocity field v (n_comp, z, y, x), without pressure."""
    out = -advection_term(basis, v, v) + viscous_term(basis, v, viscosity)
    if force is not None:
        out = out + force
    return out


def galerkin_operators(
    basis: ModalBasis, viscosity=(0.0, 0.0, 0.0), force: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(b, L, Q) of the Galerkin projection of the NS equations on ``basis`` (see module doc).

    ``viscosity`` is (nu_x, nu_y, nu_z) in m2/s (or one number for all axes); ``force`` is
    the body force (n_comp, z, y, x) in m s-2 in the basis components, or None.
    """
    nu = _viscosity_triplet(viscosity)
    r = basis.n_modes
    comps = tuple(basis.components)
    shape = basis.mean.shape
    if force is not None:
        force = np.asarray(force, dtype=float)
        if force.shape != shape:
            raise ValueError(
                f"force has shape {force.shape}; expected {shape} (n_comp, z, y, x) for components {comps}"
            )
    # extended set: index 0 is the mean field, 1..r the modes
    E = np.concatenate([basis.mean[None], basis.modes], axis=0)  # (r+1, nc, z, y, x)
    grad = gradients(basis, E)  # (r+1, nc, 3, z, y, x)
    adv = advecting_velocity(E, comps)  # (r+1, 3, z, y, x)
    W = (basis.modes * basis.quadrature).reshape(r, -1)  # weighted test functions

    # T[k, i, j] = < (e_i . grad) e_j, phi_k >  for i, j over the extended set
    T = np.empty((r, r + 1, r + 1))
    n_ext = r + 1
    for i in range(n_ext):
        Ai = adv[i]  # (3, z, y, x)
        conv = Ai[0] * grad[:, :, 0] + Ai[1] * grad[:, :, 1] + Ai[2] * grad[:, :, 2]  # (r+1, nc, z, y, x)
        T[:, i, :] = W @ conv.reshape(n_ext, -1).T

    visc = viscous_term(basis, E, nu)  # (r+1, nc, z, y, x)
    Dproj = W @ visc.reshape(n_ext, -1).T  # (r, r+1): <D e_j, phi_k>

    b = -T[:, 0, 0] + Dproj[:, 0]
    if force is not None:
        b = b + W @ force.reshape(-1)
    L = -T[:, 0, 1:] - T[:, 1:, 0] + Dproj[:, 1:]
    Q = -T[:, 1:, 1:]
    return b, L, Q


def dataset_viscosity(ds: xr.Dataset, viscosity_m2ps=None) -> np.ndarray:
    """(nu_x, nu_y, nu_z): ``viscosity_m2ps`` when given, else the dataset's viscosity_x/y/z attributes."""
    if viscosity_m2ps is not None:
        return _viscosity_triplet(viscosity_m2ps, "viscosity_m2ps")
    keys = ("viscosity_x", "viscosity_y", "viscosity_z")
    missing = [k for k in keys if k not in ds.attrs]
    if missing:
        raise ValueError(
            f"the training dataset has no {', '.join(missing)} attribute(s) and "
            "viscosity_m2ps is None: give an eddy viscosity (m2/s), e.g. "
            "flow_model.viscosity_m2ps=50.0 or [50.0, 50.0, 0.5]"
        )
    return _viscosity_triplet([float(ds.attrs[k]) for k in keys], "viscosity_x/y/z attributes")


def dataset_force(ds: xr.Dataset, components: Sequence[str]) -> np.ndarray | None:
    """Body force (n_comp, z, y, x) from the ``force_*`` variables (zero for missing ones), or None."""
    names = [f"force_{c}" for c in components]
    if not any(n in ds.data_vars for n in names):
        return None
    shape = tuple(ds.sizes[d] for d in ("z", "y", "x"))
    out = np.zeros((len(components),) + shape)
    for i, n in enumerate(names):
        if n in ds.data_vars:
            da = ds[n]
            if "time" in da.dims:
                raise ValueError(f"{n} must be steady, dims (z, y, x); got {da.dims}")
            out[i] = np.asarray(da.transpose("z", "y", "x").values, dtype=float)
    return out


class PODGalerkin(QuadraticROM):
    """POD basis of the training snapshots and the Galerkin-projected NS dynamics on it.

    n_modes, energy: POD truncation (see ``romexp.rom.pod.fit_pod``).
    viscosity_m2ps: None takes viscosity_x/y/z from the dataset attributes; a number or
        (nu_x, nu_y, nu_z) sets an (eddy) viscosity, overriding the attributes.
    max_substep_s, bound_factor: RK4 substep and blow-up bound of ``QuadraticROM``.
    max_memory_mb: None holds the training snapshots in memory (``fit_pod``); a number (MB) fits
        the POD and projects the training snapshots block by block within that memory
        (``romexp.rom.pod_stream``), for a lazily opened training dataset larger than memory.
    """

    def __init__(
        self,
        n_modes: int | None = 10,
        energy: float | None = None,
        viscosity_m2ps=None,
        max_substep_s: float = 600.0,
        bound_factor: float = 3.0,
        max_memory_mb: float | None = None,
    ):
        check_truncation(n_modes, energy)
        if max_memory_mb is not None and not (isinstance(max_memory_mb, (int, float)) and max_memory_mb > 0):
            raise ValueError(f"max_memory_mb={max_memory_mb!r} must be a positive number (MB) or null")
        self.max_memory_mb = max_memory_mb
        self.n_modes_requested = n_modes
        self.energy = energy
        if viscosity_m2ps is not None:
            _viscosity_triplet(viscosity_m2ps, "viscosity_m2ps")  # fails here, before any data
        self.viscosity_m2ps = viscosity_m2ps
        self.max_substep_s, self.bound_factor = check_integration(max_substep_s, bound_factor)

    def fit(self, train: xr.Dataset) -> PODGalerkin:
        nu = dataset_viscosity(train, self.viscosity_m2ps)
        cap = getattr(self, "max_memory_mb", None)
        if cap is None:
            self.basis_ = pod_from_dataset(train, n_modes=self.n_modes_requested, energy=self.energy)
        else:
            from romexp.rom.pod_stream import fit_pod_streamed

            self.basis_ = fit_pod_streamed(train, n_modes=self.n_modes_requested, energy=self.energy, max_memory_mb=cap)
        self.viscosity_ = nu
        self.force_ = dataset_force(train, self.basis_.components)
        self.b_, self.L_, self.Q_ = galerkin_operators(self.basis_, nu, self.force_)
        if cap is None:
            self.train_coeffs_ = self.basis_.project(stack_velocity(train, self.basis_.components))
        else:
            from romexp.rom.pod_stream import project_streamed

            self.train_coeffs_ = project_streamed(self.basis_, train, max_memory_mb=cap)
        self._set_bound(self.train_coeffs_)
        self._fit_statistics(train)
        return self
