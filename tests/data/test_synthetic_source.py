"""The built-in Navier–Stokes source (romexp.data.synthetic): contract, physical units, cache."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from helpers.ns_case import TINY
from romexp.data import ns
from romexp.data.contract import stack_velocity, validate_dataset
from romexp.data.grid import Grid
from romexp.data.synthetic import NavierStokesSource, PhysicalScaling

# tiny and short: 8^3 grid, 6 h spin-up, 6 h train, 2 h gap, 3 h test (~100 RK4 steps)
CONF = Path(__file__).resolve().parents[2] / "romexp" / "conf" / "data" / "navier_stokes.yaml"


@pytest.fixture(scope="module")
def tiny_source():
    return NavierStokesSource(**TINY, use_cache=False)


@pytest.fixture(scope="module")
def tiny_data(tiny_source):
    return tiny_source.load()


# ------------------------------------------------------------------------------ helpers
def physical_rhs(v: np.ndarray, f: np.ndarray, grid: Grid, nus) -> np.ndarray:
    """-(v.grad)v + sum_j nu_j d^2 v/dx_j^2 + f in physical units, with the grid's derivatives."""
    out = np.empty_like(v)
    for i in range(3):
        adv = v[0] * grid.diff(v[i], "x") + v[1] * grid.diff(v[i], "y") + v[2] * grid.diff(v[i], "z")
        visc = sum(nu * grid.diff(v[i], d, order=2) for nu, d in zip(nus, "xyz"))
        out[i] = -adv + visc + f[i]
    return out


def weighted_inner(a: np.ndarray, b: np.ndarray, grid: Grid, c) -> float:
    return float(sum(c[i] * grid.integrate(a[i] * b[i]) for i in range(3)))


def curl(q: np.ndarray, grid: Grid) -> np.ndarray:
    return np.stack(
        [
            grid.diff(q[2], "y") - grid.diff(q[1], "z"),
            grid.diff(q[0], "z") - grid.diff(q[2], "x"),
            grid.diff(q[1], "x") - grid.diff(q[0], "y"),
        ]
    )


def low_pass(v: np.ndarray, kmax: int) -> np.ndarray:
    """Keep the Fourier modes |k_i| <= kmax of periodic fields (..., z, y, x)."""
    vh = np.fft.fftn(v, axes=(-3, -2, -1))
    keep = np.ones(v.shape[-3:], bool)
    for ax, n in zip(range(3), v.shape[-3:]):
        k = np.abs(np.fft.fftfreq(n, 1.0 / n))
        shape = [1, 1, 1]
        shape[ax] = n
        keep &= (k <= kmax).reshape(shape)
    return np.real(np.fft.ifftn(vh * keep, axes=(-3, -2, -1)))


def check_physical_equations(v, dvdt, f, grid: Grid, nus, c, phis) -> None:
    """dv/dt - [-(v.grad)v + sum nu_j d_j^2 v + f] = -G grad p: orthogonal (weights c) to every
    divergence-free phi, and c * residual is curl-free; with unit weights orthogonality fails."""
    R = physical_rhs(v, f, grid, nus)
    r = dvdt - R
    q = np.asarray(c)[:, None, None, None] * r
    assert np.abs(curl(q, grid)).max() < 1e-9 * np.abs(curl(np.asarray(c)[:, None, None, None] * R, grid)).max()
    assert np.abs(q).max() > 1e-3 * np.abs(np.asarray(c)[:, None, None, None] * R).max()  # p != 0
    for phi in phis:
        div = grid.diff(phi[0], "x") + grid.diff(phi[1], "y") + grid.diff(phi[2], "z")
        scale_div = sum(np.abs(grid.diff(phi[i], d)).max() for i, d in enumerate("xyz"))
        assert np.abs(div).max() < 1e-12 * scale_div
        scale = abs(weighted_inner(dvdt, phi, grid, c)) + abs(weighted_inner(R, phi, grid, c))
        assert abs(weighted_inner(r, phi, grid, c)) < 1e-11 * scale
        # the weights are what make the pressure drop out
        assert abs(weighted_inner(r, phi, grid, np.ones(3))) > 1e-4 * abs(weighted_inner(R, phi, grid, np.ones(3)))


def random_solenoidal(g: ns.SpectralGrid, seed: int, kmax: int = 1) -> np.ndarray:
    rng = np.random.default_rng(seed)
    uh = ns.prepare(g, low_pass(rng.standard_normal((3, *g.shape)), kmax))
    return g.ifft(uh)


# ------------------------------------------------------------------------------ physics
def test_physical_mapping_satisfies_the_physical_equations():
    """Anisotropic box (Lx != Ly != Lz): the solver's nondimensional RHS, mapped to physical
    units, equals -(v.grad)v + sum nu_j d_j^2 v + f up to -G grad p."""
    sc = PhysicalScaling(Lx=8e5, Ly=6e5, Lz=1.2e4, U=12.0, x0=-4e5, y0=-3e5, z0=1.5e4)
    g = ns.make_grid(8, 8, 8)
    nu = 0.05
    uh = ns.prepare(g, 1.2 * random_solenoidal(g, 0))  # |k_i| <= 1: products exact on the grid
    fh = ns.project(g, g.fft(ns.helical_forcing(1, 0.3, g) + 0.2 * random_solenoidal(g, 1)))
    dvdt = sc.velocity_factors[:, None, None, None] / sc.T * g.ifft(ns.ns_rhs(uh, g, nu, fh))
    v = sc.velocity_to_physical(g.ifft(uh))
    f = sc.force_to_physical(g.ifft(fh))
    x, y, z = sc.coords(g)
    grid = Grid(x=x, y=y, z=z, periodic=frozenset("xyz"))
    assert grid.period("x") == pytest.approx(sc.Lx) and grid.period("z") == pytest.approx(sc.Lz)
    np.testing.assert_allclose(sc.viscosities(nu), nu * sc.lengths**2 / (4 * np.pi**2 * sc.T))
    np.testing.assert_allclose(sc.inner_product_weights, [1.0, (8 / 6) ** 2, (800 / 12) ** 2])
    np.testing.assert_allclose(sc.velocity_factors, [12.0, 12.0 * 6 / 8, 12.0 * 12 / 800])
    phis = [v, sc.velocity_to_physical(random_solenoidal(g, 2)), sc.velocity_to_physical(random_solenoidal(g, 3))]
    check_physical_equations(v, dvdt, f, grid, sc.viscosities(nu), sc.inner_product_weights, phis)


def test_dataset_metadata_makes_the_physical_equations_hold(tiny_source, tiny_data):
    """The same check with everything on the physical side taken from the dataset itself:
    Grid.from_dataset, viscosity_x/y/z, force_u/v/w, inner_product_weights."""
    ds = tiny_data.train
    sc = tiny_source.scaling()
    grid = Grid.from_dataset(ds)
    nus = [ds.attrs[f"viscosity_{d}"] for d in "xyz"]
    c = np.asarray(ds.attrs["inner_product_weights"], float)
    f = np.stack([ds[f"force_{d}"].values for d in "uvw"])
    v = low_pass(stack_velocity(ds)[3], 1)  # a data snapshot, low-passed so products are exact
    g = tiny_source.spectral_grid()
    nu_hat = float(ds.attrs["ns_viscosity"])
    uh = ns.prepare(g, sc.velocity_to_nondim(v))
    fh = g.fft(f / sc.force_factors[:, None, None, None])
    dvdt = sc.velocity_factors[:, None, None, None] / sc.T * g.ifft(ns.ns_rhs(uh, g, nu_hat, fh))
    phis = [v, sc.velocity_to_physical(random_solenoidal(g, 5))]
    check_physical_equations(v, dvdt, f, grid, nus, c, phis)


def test_snapshots_follow_the_solver_in_physical_time(tiny_source, tiny_data):
    """Snapshot j+1 is snapshot j advanced by the solver for time[j+1] - time[j] seconds / T."""
    sc = tiny_source.scaling()
    g = tiny_source.spectral_grid()
    for ds in (tiny_data.train, tiny_data.test):
        V = stack_velocity(ds)
        f = np.stack([ds[f"force_{d}"].values for d in "uvw"])
        fh = ns.project(g, g.fft(f / sc.force_factors[:, None, None, None]))
        t = ds["time"].values
        for j in (0, V.shape[0] - 2):
            uh = ns.prepare(g, sc.velocity_to_nondim(V[j]))
            uh, _ = ns.integrate(uh, (t[j + 1] - t[j]) / sc.T, g, tiny_source.viscosity, fh, tiny_source.cfl)
            np.testing.assert_allclose(
                sc.velocity_to_physical(g.ifft(uh)), V[j + 1], rtol=0, atol=1e-9 * np.abs(V[j + 1]).max()
            )
        assert np.abs(V[-1] - V[0]).max() > 1e-2 * np.abs(V).max()  # not frozen


def test_data_are_divergence_free_in_physical_units(tiny_data):
    for ds in (tiny_data.train, tiny_data.test):
        grid = Grid.from_dataset(ds)
        for v in stack_velocity(ds)[[0, -1]]:
            terms = [grid.diff(v[0], "x"), grid.diff(v[1], "y"), grid.diff(v[2], "z")]
            assert np.abs(sum(terms)).max() < 1e-12 * max(np.abs(t).max() for t in terms)


def test_laminar_start_is_the_layered_helical_wind():
    """Without perturbation the laminar state is exact and steady: u = A sin(2 pi k (z - z0)/Lz),
    v = A cos(...), w = 0, A = F/(nu k^2) U, at every snapshot."""
    src = NavierStokesSource(**{**TINY, "perturbation": 0.0}, use_cache=False)
    data = src.load()
    A = src.forcing_amplitude / (src.viscosity * src.forcing_k**2) * src.speed_scale_mps
    assert data.train.attrs["laminar_speed_mps"] == pytest.approx(A)
    for ds in (data.train, data.test):
        z = ds["z"].values
        phase = 2 * np.pi * src.forcing_k * (z - z[0]) / ((src.alt_max_km - src.alt_min_km) * 1e3)
        V = stack_velocity(ds)
        shape = V[:, 0].shape
        np.testing.assert_allclose(
            V[:, 0], np.broadcast_to(A * np.sin(phase)[None, :, None, None], shape), atol=1e-10 * A
        )
        np.testing.assert_allclose(
            V[:, 1], np.broadcast_to(A * np.cos(phase)[None, :, None, None], shape), atol=1e-10 * A
        )
        np.testing.assert_allclose(V[:, 2], 0.0, atol=1e-10 * A)


# ------------------------------------------------------------------------------ contract
def test_datasets_obey_the_contract(tiny_source, tiny_data):
    src = tiny_source
    L, Lz = 2 * src.half_width_km * 1e3, (src.alt_max_km - src.alt_min_km) * 1e3
    for name, ds, n in (("train", tiny_data.train, 7), ("test", tiny_data.test, 4)):
        validate_dataset(ds, name=name)
        assert ds.sizes == {"time": n, "z": 8, "y": 8, "x": 8}
        for var in "uvw":
            assert ds[var].dims == ("time", "z", "y", "x") and ds[var].attrs["units"] == "m s-1"
            assert ds[var].dtype == np.float64
            assert ds[f"force_{var}"].dims == ("z", "y", "x") and ds[f"force_{var}"].attrs["units"] == "m s-2"
        for dim, unit in (("time", "s"), ("x", "m"), ("y", "m"), ("z", "m")):
            assert ds[dim].attrs["units"] == unit
        np.testing.assert_allclose(ds["time"].values, np.arange(n) * 3600.0)
        np.testing.assert_allclose(ds["x"].values, -L / 2 + L * np.arange(8) / 8)
        np.testing.assert_allclose(ds["y"].values, -L / 2 + L * np.arange(8) / 8)
        np.testing.assert_allclose(ds["z"].values, src.alt_min_km * 1e3 + Lz * np.arange(8) / 8)
        assert "segment" not in ds.coords
        a = ds.attrs
        assert a["source"] == "navier_stokes" and a["periodic"] == "x y z"
        assert isinstance(a["t0"], str) and a["span"] == name
        np.testing.assert_allclose(a["inner_product_weights"], [1.0, 1.0, (L / Lz) ** 2])
        T = L / (2 * np.pi * src.speed_scale_mps)
        assert a["ns_time_scale_s"] == pytest.approx(T)
        for d, Ld in (("x", L), ("y", L), ("z", Lz)):
            assert a[f"viscosity_{d}"] == pytest.approx(src.viscosity * Ld**2 / (4 * np.pi**2 * T))
        assert a["ns_viscosity"] == src.viscosity and a["ns_forcing_k"] == src.forcing_k
        assert a["param_seed"] == src.seed
        # w carries the Lz/Lx factor of the mapping: far weaker than the horizontal wind
        assert np.abs(ds["w"]).max() < 0.1 * np.abs(ds["u"]).max()
        assert np.abs(ds["force_w"]).max() == 0.0
    tr, te = tiny_data.train.attrs, tiny_data.test.attrs
    assert tr["t_offset_s"] == pytest.approx(6 * 3600.0)
    assert te["t_offset_s"] == pytest.approx(tr["t_offset_s"] + 6 * 3600.0 + 2 * 3600.0)
    assert tiny_data.dt_s == 3600.0


# ------------------------------------------------------------------------------ validation
@pytest.mark.parametrize(
    "bad, match",
    [
        ({"nx": 7}, "nx=7"),
        ({"ny": 2}, "ny=2"),
        ({"nz": 8.0}, "nz=8.0"),
        ({"half_width_km": -1.0}, "half_width_km=-1.0"),
        ({"alt_max_km": 10.0}, "alt_max_km=10.0.*alt_min_km"),
        ({"speed_scale_mps": 0.0}, "speed_scale_mps=0.0"),
        ({"viscosity": 0.0}, "viscosity=0.0"),
        ({"forcing_k": 3}, "forcing_k=3.*nz/3"),
        ({"forcing_k": 0}, "forcing_k=0"),
        ({"forcing_amplitude": float("nan")}, "forcing_amplitude=nan"),
        ({"train_days": 0.01}, "train_days=0.01.*multiple"),
        ({"test_hours": 1.5}, "test_hours=1.5.*multiple"),
        ({"snapshot_dt_min": 0.0}, "snapshot_dt_min=0.0"),
        ({"gap_h": -1.0}, "gap_h=-1.0"),
        ({"spinup_h": "long"}, "spinup_h='long'"),
        ({"cfl": 2.0}, "cfl=2.0"),
        ({"seed": 1.5}, "seed=1.5"),
    ],
)
def test_bad_parameters_are_refused_before_any_work(bad, match, monkeypatch, tmp_path):
    def boom(self):
        raise AssertionError("generate() must not run on bad parameters")

    monkeypatch.setattr(NavierStokesSource, "generate", boom)
    with pytest.raises(ValueError, match=match):
        NavierStokesSource(**{**TINY, **bad}, cache_dir=str(tmp_path)).load()
    assert not any(tmp_path.iterdir())


# ------------------------------------------------------------------------------ cache
class CountingGenerate:
    def __init__(self, monkeypatch):
        self.calls = 0
        real = NavierStokesSource.generate

        def counted(src):
            self.calls += 1
            return real(src)

        monkeypatch.setattr(NavierStokesSource, "generate", counted)


def assert_same_data(a, b):
    for x, y in ((a.train, b.train), (a.test, b.test)):
        for var in ("u", "v", "w", "force_u", "force_v", "force_w", "time", "x", "y", "z"):
            np.testing.assert_array_equal(x[var].values, y[var].values)
        assert x.attrs["checksum"] == y.attrs["checksum"]


def test_cache_hit_miss_and_determinism(tmp_path, monkeypatch, tiny_data):
    gen = CountingGenerate(monkeypatch)
    src = NavierStokesSource(**TINY, cache_dir=str(tmp_path))
    first = src.load()
    assert gen.calls == 1 and src.cache_path().exists()
    assert [p.name for p in tmp_path.iterdir()] == [src.cache_path().name]  # no temp files left
    umask = os.umask(0)
    os.umask(umask)
    assert src.cache_path().stat().st_mode & 0o777 == 0o666 & ~umask
    assert_same_data(first, tiny_data)  # same parameters + seed -> identical numbers
    second = NavierStokesSource(**TINY, cache_dir=str(tmp_path)).load()
    assert gen.calls == 1  # cache hit
    assert_same_data(first, second)
    assert second.train.attrs["inner_product_weights"] == first.train.attrs["inner_product_weights"]
    # parameters that do not change the numbers do not change the key; ints equal floats
    assert (
        NavierStokesSource(
            **{**TINY, "half_width_km": 500, "progress": True}, cache_dir="elsewhere", use_cache=False
        ).cache_key()
        == src.cache_key()
    )
    # a changed parameter is a new file and a new simulation
    other = NavierStokesSource(**{**TINY, "seed": 1}, cache_dir=str(tmp_path))
    assert other.cache_key() != src.cache_key()
    third = other.load()
    assert gen.calls == 2
    assert np.abs(third.train["u"].values - first.train["u"].values).max() > 1e-3
    assert NavierStokesSource(**{**TINY, "viscosity": 0.1}).cache_key() != src.cache_key()
    assert NavierStokesSource(**{**TINY, "gap_h": 3.0}).cache_key() != src.cache_key()


def _array_offset(path: Path, arr: np.ndarray) -> int:
    blob = path.read_bytes()
    for order in ("<", ">"):
        needle = np.ascontiguousarray(arr, dtype=f"{order}f8").tobytes()[:256]
        i = blob.find(needle)
        if i >= 0:
            return i
    raise AssertionError("array bytes not found in the file")


@pytest.mark.parametrize("damage", ["truncate", "corrupt_data", "garbage", "stale"])
def test_damaged_cache_file_is_regenerated(damage, tmp_path, monkeypatch):
    src = NavierStokesSource(**TINY, cache_dir=str(tmp_path))
    good = src.load()
    path = src.cache_path()
    if damage == "truncate":
        blob = path.read_bytes()
        path.write_bytes(blob[: int(len(blob) * 0.6)])
    elif damage == "corrupt_data":  # silent corruption inside the data: only the checksum sees it
        off = _array_offset(path, good.test["u"].values[1].ravel())
        with open(path, "r+b") as fh:
            fh.seek(off + 64)
            fh.write(np.full(8, 1.2345, dtype="<f8").tobytes())
    elif damage == "garbage":
        path.write_bytes(b"not a netCDF file" * 10)
    elif damage == "stale":  # a valid file of other parameters under this name
        other = NavierStokesSource(**{**TINY, "seed": 7}, cache_dir=str(tmp_path / "o"))
        other.load()
        other.cache_path().replace(path)
    gen = CountingGenerate(monkeypatch)
    again = NavierStokesSource(**TINY, cache_dir=str(tmp_path)).load()
    assert gen.calls == 1
    assert_same_data(again, good)
    gen.calls = 0
    assert_same_data(NavierStokesSource(**TINY, cache_dir=str(tmp_path)).load(), good)
    assert gen.calls == 0  # the rewritten file is a valid cache


# ------------------------------------------------------------------------------ config
def test_hydra_option_lists_every_parameter_with_its_default(monkeypatch, tmp_path):
    import dataclasses

    from hydra.utils import instantiate
    from omegaconf import OmegaConf

    cfg = OmegaConf.load(CONF)
    assert cfg._target_ == "romexp.data.synthetic.NavierStokesSource"
    fields = {f.name: f.default for f in dataclasses.fields(NavierStokesSource)}
    keys = set(cfg.keys()) - {"_target_"}
    assert keys == set(fields)
    # the cache lives under paths.cache_dir ($ROMEXP_CACHE_DIR, else the user cache directory)
    assert OmegaConf.to_container(cfg)["cache_dir"] == "${paths.cache_dir}"
    assert fields["cache_dir"] is None  # the Python default: romexp.paths.cache_dir()
    for k in keys - {"cache_dir"}:
        assert cfg[k] == fields[k], k
    monkeypatch.setenv("ROMEXP_CACHE_DIR", str(tmp_path))
    from romexp.paths import cache_dir

    src = instantiate(OmegaConf.merge({"paths": {"cache_dir": cache_dir()}}, {"data": cfg}).data)
    assert src == NavierStokesSource(cache_dir=str(tmp_path))
    assert NavierStokesSource().cache_path().parent == tmp_path == src.cache_path().parent
    assert src.cache_key() == NavierStokesSource().cache_key()
