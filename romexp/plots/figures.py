"""The paper's figures as pure plotting functions (arrays in, PNG out).

Every function takes arrays or romexp objects plus an output ``path``, saves one PNG at
``style.DPI`` and returns the Path; with ``return_fig=True`` it returns ``(path, fig)`` so the
Figure can be inspected (tests) or restyled. No MLflow and no I/O beyond the saved file.

Units on the page: horizontal positions in km, altitude in km, time in h, speeds in m/s,
mean-squared velocity in m^2/s^2. Inputs are SI (m, s, m/s) as everywhere in romexp.

Wind direction convention (``wind_direction_deg``, performance figure): the direction the
wind blows TOWARD, in degrees clockwise from north, in [0, 360): a wind toward the east
(u > 0, v = 0) is 90 deg, toward the north 0 deg, toward the south 180 deg. (The
meteorological "from" direction is this plus 180 deg.)
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd
from matplotlib import patheffects
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.ticker import FuncFormatter, MaxNLocator
from matplotlib.transforms import Bbox
from mpl_toolkits.mplot3d import Axes3D

from romexp.conventions import HOUR, KM
from romexp.data.grid import Grid
from romexp.plots import style as S

# --------------------------------------------------------------------------------------------
# helpers


def wind_direction_deg(u, v) -> np.ndarray:
    """Direction the wind blows toward, degrees clockwise from north, in [0, 360)."""
    d = np.degrees(np.arctan2(np.asarray(u, float), np.asarray(v, float)))
    return np.mod(d, 360.0)


def horizontal_msv(field: np.ndarray, components=("u", "v", "w")) -> np.ndarray:
    """u^2 + v^2 (m^2/s^2) of a field (..., n_comp, z, y, x) whose components are ``components``."""
    comps = tuple(components)
    iu, iv = comps.index("u"), comps.index("v")
    f = np.asarray(field, float)
    return f[..., iu, :, :, :] ** 2 + f[..., iv, :, :, :] ** 2


def wind_profile_along(truth, x: np.ndarray, t: np.ndarray) -> dict:
    """Background of the performance figure: the TRUE wind at the agent's horizontal position.

    For each time t_k (s) and state x_k (m; only its horizontal part is used) the wind of
    ``truth`` (a ``romexp.sim.truth.TrueWind``) is sampled at (x_k, y_k, z_j) for every
    altitude level z_j of the truth's grid. Positions outside the grid box are read at its
    nearest face, as in the closed loop. Returns ``{"t": (T,) s, "z": (nz,) m,
    "u": (T, nz) m/s, "v": (T, nz) m/s}``.
    """
    x = np.atleast_2d(np.asarray(x, float))
    t = np.asarray(t, float).reshape(-1)
    n = min(x.shape[0], t.size)
    z = np.asarray(truth.grid.z, float)
    comps = tuple(truth.components)
    iu, iv = comps.index("u"), comps.index("v")
    u = np.empty((n, z.size))
    v = np.empty((n, z.size))
    for k in range(n):
        pts = np.column_stack([np.full(z.size, x[k, 0]), np.full(z.size, x[k, 1]), z])
        w = truth.at(pts, float(t[k]))
        u[k], v[k] = w[:, iu], w[:, iv]
    return {"t": t[:n].copy(), "z": z.copy(), "u": u, "v": v}


def _profile_arrays(wp) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(t s, z m, u (T, nz), v (T, nz)) from a dict or an xarray Dataset with dims (time, z)."""
    if isinstance(wp, Mapping):
        t = wp["t"] if "t" in wp else wp["time"]
        return (
            np.asarray(t, float),
            np.asarray(wp["z"], float),
            np.asarray(wp["u"], float),
            np.asarray(wp["v"], float),
        )
    # xarray.Dataset
    tname = "time" if "time" in wp.coords else "t"
    u = wp["u"].transpose(tname, "z").values
    v = wp["v"].transpose(tname, "z").values
    return np.asarray(wp[tname].values, float), np.asarray(wp["z"].values, float), u, v


def _box(domain_box) -> np.ndarray:
    """[[x0, x1], [y0, y1], [z0, z1]] in m from a Grid, a ModalBasis or a 3x2 array-like."""
    if hasattr(domain_box, "grid"):
        domain_box = domain_box.grid
    if isinstance(domain_box, Grid):
        g = domain_box
        return np.array([[g.x[0], g.x[-1]], [g.y[0], g.y[-1]], [g.z[0], g.z[-1]]], float)
    b = np.asarray(domain_box, float)
    if b.shape != (3, 2):
        raise ValueError(f"domain_box must be a Grid or [[x0, x1], [y0, y1], [z0, z1]] in m; got shape {b.shape}")
    return b


def _edges(c: np.ndarray) -> np.ndarray:
    """Cell edges (n+1,) around centres c (n,): midpoints, ends extended by half a step."""
    c = np.asarray(c, float)
    if c.size == 1:
        return np.array([c[0] - 0.5, c[0] + 0.5])
    mid = 0.5 * (c[1:] + c[:-1])
    return np.concatenate([[c[0] - (mid[0] - c[0])], mid, [c[-1] + (c[-1] - mid[-1])]])


def _interior_ticks(lo: float, hi: float, n: int = 3) -> np.ndarray:
    """Round tick values inside (lo, hi), none within 8 % of the span from an edge (panels abut)."""
    m = 0.08 * (hi - lo)
    for nb in range(n, n + 4):
        ticks = np.asarray(MaxNLocator(nbins=nb, steps=[1, 2, 2.5, 5, 10]).tick_values(lo, hi))
        inner = ticks[(ticks >= lo + m) & (ticks <= hi - m)]
        if inner.size >= min(n, 2):
            return inner
    return ticks[(ticks >= lo) & (ticks <= hi)]


def _fmt_hour(h: float) -> str:
    return f"{float(h):.1f}".rstrip("0").rstrip(".")


def _halo(width: float = 2.0, color: str = "white"):
    return [patheffects.withStroke(linewidth=width, foreground=color)]


# --------------------------------------------------------------------------------------------
# 1. predicted vs actual mean-squared horizontal velocity (paper Figs. 1-2)


def default_levels(nz: int, n: int = 3) -> list[int]:
    """``n`` z-indices spread over the levels, away from the very bottom and top."""
    if nz <= n:
        return list(range(nz))
    lo, hi = (1, nz - 2) if nz >= n + 2 else (0, nz - 1)
    return sorted({int(np.floor(i + 0.5)) for i in np.linspace(lo, hi, n)})


def plot_field_slices(basis, a_hat, true_field, hour, path, levels=None, *, return_fig: bool = False):
    """Heat maps of u^2 + v^2 (m^2/s^2) at a few altitudes: predicted (top row) vs actual (bottom).

    ``a_hat`` (r,) coefficients at that time (predicted = ``basis.reconstruct(a_hat)``);
    ``true_field`` (n_comp, z, y, x) m/s in ``basis.components`` order; ``hour`` only labels the
    figure; ``levels`` are z-indices into ``basis.grid.z`` (default: three spread levels).
    Both rows share one colour scale (viridis) and one labelled colour bar.
    """
    g = basis.grid
    pred = horizontal_msv(basis.reconstruct(np.asarray(a_hat, float)), basis.components)
    true = horizontal_msv(np.asarray(true_field, float), basis.components)
    lev = default_levels(g.z.size) if levels is None else [int(i) for i in np.atleast_1d(levels)]
    for i in lev:
        if not -g.z.size <= i < g.z.size:
            raise ValueError(f"levels: index {i} outside the grid's {g.z.size} altitude levels")
    lev = [i % g.z.size for i in lev]
    vmin = float(min(pred[lev].min(), true[lev].min()))
    vmax = float(max(pred[lev].max(), true[lev].max()))
    xk, yk = g.x / KM, g.y / KM
    ncol = len(lev)
    aspect = (yk[-1] - yk[0]) / max(xk[-1] - xk[0], 1e-9)
    cb_w = 0.55
    panel_w = (S.COLUMN_WIDTH_IN - 0.45 - cb_w) / ncol
    height = 2 * panel_w * aspect + 0.8
    with S.style():
        fig = S.new_figure(S.COLUMN_WIDTH_IN, height, layout="compressed")
        axes = fig.subplots(2, ncol, sharex=True, sharey=True, squeeze=False)
        mesh = None
        for row, (name, f) in enumerate((("Predicted", pred), ("Actual", true))):
            for col, k in enumerate(lev):
                ax = axes[row, col]
                mesh = ax.pcolormesh(
                    xk, yk, f[k], cmap=S.CMAP_SEQUENTIAL, vmin=vmin, vmax=vmax, shading="nearest", rasterized=True
                )
                ax.set_aspect("equal")
                ax.tick_params(length=2, pad=1.5)
                if row == 0:
                    ax.set_title(f"$z$ = {g.z[k] / KM:.1f} km", pad=2)
                if row == 1:
                    ax.set_xlabel("$x$ (km)", labelpad=1)
                if col == 0:
                    ax.set_ylabel(f"{name}\n$y$ (km)", labelpad=1)
        xl = (
            (xk[0] - 0.5 * (xk[1] - xk[0]), xk[-1] + 0.5 * (xk[-1] - xk[-2])) if xk.size > 1 else (xk[0] - 1, xk[0] + 1)
        )
        yl = (
            (yk[0] - 0.5 * (yk[1] - yk[0]), yk[-1] + 0.5 * (yk[-1] - yk[-2])) if yk.size > 1 else (yk[0] - 1, yk[0] + 1)
        )
        axes[0, 0].set_xticks(_interior_ticks(*xl, n=3))
        axes[0, 0].set_yticks(_interior_ticks(*yl, n=4))
        axes[0, 0].set_xlim(*xl)
        axes[0, 0].set_ylim(*yl)
        assert mesh is not None  # at least one panel was drawn
        cb = fig.colorbar(mesh, ax=axes, shrink=0.9, pad=0.02, aspect=25)
        cb.set_label(r"$u^2 + v^2$ (" + S.U_MS2 + ")")
        cb.ax.tick_params(length=2)
        fig.suptitle(f"Mean-squared horizontal velocity, $t$ = {_fmt_hour(hour)} h")
    return S.save(fig, path, return_fig)


# --------------------------------------------------------------------------------------------
# 2. field RMSE over time (paper Fig. 3)


def plot_field_rmse(t_s, field_rmse, path, others=None, *, label: str = "Estimate", return_fig: bool = False):
    """RMSE (m/s) of the estimated horizontal wind field vs time (h).

    ``t_s`` (s) may be one longer than ``field_rmse`` (the loop's state times); it is cut to
    match. ``others``: optional ``{name: values}`` (same times) or ``{name: (t_s, values)}``
    series to overlay, e.g. an open-loop estimate or the POD truncation floor.
    """
    rmse = np.asarray(field_rmse, float).reshape(-1)
    t = np.asarray(t_s, float).reshape(-1)[: rmse.size] / HOUR
    with S.style():
        fig = S.new_figure(S.COLUMN_WIDTH_IN, 1.9)
        ax = fig.add_subplot()
        ax.plot(t, rmse, color=S.PALETTE[0], label=label, zorder=3)
        for i, (name, series) in enumerate((others or {}).items()):
            if isinstance(series, tuple) and len(series) == 2:
                ts, ys = np.asarray(series[0], float), np.asarray(series[1], float)
            else:
                ys = np.asarray(series, float)
                ts = np.asarray(t_s, float)
            ts = ts.reshape(-1)[: ys.size] / HOUR
            ls = ("--", ":", "-.")[i % 3]
            ax.plot(ts, ys, color=S.PALETTE[(i + 1) % len(S.PALETTE)], ls=ls, label=name)
        ax.set_xlabel("Time (h)")
        ax.set_ylabel("Field RMSE (" + S.U_MPS + ")")
        ax.set_xlim(t[0] if t.size else 0, t[-1] if t.size else 1)
        ax.set_ylim(bottom=0)
        ax.grid(True)
        if others:
            ax.legend(loc="best")
    return S.save(fig, path, return_fig)


# --------------------------------------------------------------------------------------------
# 3. 3-D trajectory (paper Figs. 4-5)


def plot_trajectory_3d(
    x,
    target,
    radius,
    domain_box,
    path,
    title=None,
    *,
    return_fig: bool = False,
    elev: float = 24.0,
    azim: float = -58.0,
    extent: str = "domain",
):
    """The 3-D path (x, y, altitude in km) with the domain box, the radius cylinder and the target.

    ``x`` (K+1, 3) m; ``target`` (2,) m; ``radius`` m; ``domain_box`` a Grid / ModalBasis or
    [[x0, x1], [y0, y1], [z0, z1]] in m. Grey wireframe = domain, blue translucent cylinder =
    radius around the target, red dashed vertical line = target, light grey line on the floor
    = ground track; start (circle) and end (square) are marked. ``extent``: "domain" (the
    horizontal axes span the domain box, the path and the cylinder) or "path" (they zoom to
    the path and the cylinder, 10 % margin; the box is clipped to the view).
    """
    if extent not in ("domain", "path"):
        raise ValueError(f"extent={extent!r}: expected 'domain' or 'path'")
    p = np.asarray(x, float) / KM
    tx, ty = np.asarray(target, float)[:2] / KM
    r = float(radius) / KM
    b = _box(domain_box) / KM
    z0, z1 = b[2]  # altitude range of the box (x, y ranges are drawn by _box_edges)
    with S.style():
        fig = S.new_figure(S.COLUMN_WIDTH_IN, 2.9, layout=None)
        ax = fig.add_axes((-0.04, -0.1, 1.04, 1.1), projection="3d")
        assert isinstance(ax, Axes3D)
        # domain box
        for xs, ys, zs in _box_edges(b):
            ax.plot(xs, ys, zs, color=S.C_BOX, lw=0.6, zorder=1, axlim_clip=extent == "path")
        # radius cylinder
        th = np.linspace(0, 2 * np.pi, 73)
        zz = np.array([z0, z1])
        TH, ZZ = np.meshgrid(th, zz)
        ax.plot_surface(
            tx + r * np.cos(TH),
            ty + r * np.sin(TH),
            ZZ,
            color=S.C_RADIUS,
            alpha=0.18,
            linewidth=0,
            shade=False,
            zorder=2,
        )
        for zc in (z0, z1):
            ax.plot(tx + r * np.cos(th), ty + r * np.sin(th), np.full_like(th, zc), color=S.C_RADIUS, lw=0.6, alpha=0.8)
        # target
        ax.plot([tx, tx], [ty, ty], [z0, z1], color=S.C_TARGET, ls="--", lw=1.2, zorder=4)
        # ground track and path
        ax.plot(p[:, 0], p[:, 1], np.full(p.shape[0], z0), color=S.C_TRACK, lw=0.6, zorder=3)
        ax.plot(p[:, 0], p[:, 1], p[:, 2], color=S.C_PATH, lw=1.1, zorder=5)
        ax.scatter(
            p[0, 0],
            p[0, 1],
            p[0, 2],
            color=S.C_START,
            marker="o",
            s=14,
            depthshade=False,
            zorder=6,
            edgecolors="k",
            linewidths=0.4,
        )
        ax.scatter(
            p[-1, 0],
            p[-1, 1],
            p[-1, 2],
            color=S.C_END,
            marker="s",
            s=14,
            depthshade=False,
            zorder=6,
            edgecolors="k",
            linewidths=0.4,
        )
        lo = np.minimum(b[:, 0], p.min(0))
        hi = np.maximum(b[:, 1], p.max(0))
        lo[:2] = np.minimum(lo[:2], [tx - r, ty - r])
        hi[:2] = np.maximum(hi[:2], [tx + r, ty + r])
        if extent == "path":
            plo = np.minimum(p[:, :2].min(0), [tx - r, ty - r])
            phi = np.maximum(p[:, :2].max(0), [tx + r, ty + r])
            m = 0.1 * (phi - plo).max()
            lo[:2], hi[:2] = plo - m, phi + m
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_zlim(lo[2], hi[2])
        span = hi - lo
        ax.set_box_aspect((span[0], span[1], 0.55 * max(span[0], span[1])), zoom=1.0)
        ax.view_init(elev=elev, azim=azim)
        ax.set_xlabel("$x$ (km)", labelpad=-6)
        ax.set_ylabel("$y$ (km)", labelpad=-6)
        ax.set_zlabel("Altitude (km)", labelpad=-7)
        ax.tick_params(axis="both", which="major", pad=-3, labelsize=6)
        ax.tick_params(axis="z", pad=-1)
        for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
            axis.set_pane_color((1, 1, 1, 0))
            axis._axinfo["grid"]["linewidth"] = 0.3
            axis._axinfo["grid"]["color"] = (0.85, 0.85, 0.85, 1)
        ax.zaxis.set_major_locator(MaxNLocator(nbins=4, steps=[1, 2, 2.5, 5, 10]))
        # at the default view the x axis' upper end meets the y axis' lower end: drop those ticks
        corner = -90.0 < azim < 0.0
        ax.xaxis.set_major_locator(MaxNLocator(nbins=4, prune="upper" if corner else None))
        ax.yaxis.set_major_locator(MaxNLocator(nbins=4, prune="lower" if corner else None))
        handles = [
            Line2D([], [], color=S.C_PATH, lw=1.1, label="Path"),
            Line2D([], [], color=S.C_START, marker="o", ls="", mec="k", mew=0.4, label="Start"),
            Line2D([], [], color=S.C_END, marker="s", ls="", mec="k", mew=0.4, label="End"),
            Line2D([], [], color=S.C_TARGET, ls="--", lw=1.2, label="Target"),
            Patch(facecolor=S.C_RADIUS, alpha=0.3, edgecolor=S.C_RADIUS, lw=0.5, label=f"{r:g} km radius"),
            Line2D([], [], color=S.C_BOX, lw=0.6, label="Domain"),
            Line2D([], [], color=S.C_TRACK, lw=0.6, label="Ground track"),
        ]
        top = 1.0
        if title:
            fig.text(0.5, 1.0, title, ha="center", va="top", fontsize=S.RC["axes.titlesize"])
            top = 0.95
        fig.legend(
            handles=handles,
            loc="upper center",
            ncols=4,
            bbox_to_anchor=(0.5, top),
            columnspacing=1.0,
            handletextpad=0.4,
        )
    return S.save(fig, path, return_fig, bbox_inches=_content_bbox_3d)


def _content_bbox_3d(fig, pad_in: float = 0.06):
    """Inches box around what a 3-D figure draws (its axes' window is much larger than the cube)."""
    r = fig.canvas.get_renderer()
    boxes = []
    for ax in fig.axes:
        if getattr(ax, "name", "") == "3d":
            boxes += [a.get_tightbbox(r) for a in (ax.xaxis, ax.yaxis, ax.zaxis)]
            boxes += [ln.get_window_extent(r) for ln in ax.get_lines()]
        else:
            boxes.append(ax.get_tightbbox(r))
    boxes += [lg.get_window_extent(r) for lg in fig.legends]
    boxes += [t.get_window_extent(r) for t in fig.texts if t.get_text()]
    bb = Bbox.union([b for b in boxes if b is not None and b.width > 0 and b.height > 0])
    return bb.transformed(fig.dpi_scale_trans.inverted()).padded(pad_in)


def _box_edges(b: np.ndarray):
    (x0, x1), (y0, y1), (z0, z1) = b
    for y in (y0, y1):
        for z in (z0, z1):
            yield [x0, x1], [y, y], [z, z]
    for x in (x0, x1):
        for z in (z0, z1):
            yield [x, x], [y0, y1], [z, z]
    for x in (x0, x1):
        for y in (y0, y1):
            yield [x, x], [y, y], [z0, z1]


# --------------------------------------------------------------------------------------------
# 4. performance: altitude over wind direction, u_z, distance (paper Figs. 6-7)


def plot_performance(
    t_s,
    x,
    u,
    target,
    wind_profile,
    path,
    radius=None,
    *,
    u_max=None,
    show_bearing: bool = True,
    return_fig: bool = False,
):
    """Altitude (km), vertical speed command u_z (m/s) and distance to target (km) vs time (h).

    ``t_s`` (K+1,) s and ``x`` (K+1, 3) m the states, ``u`` (K,) m/s the applied inputs (held
    over [t_k, t_k+1), drawn as steps), ``target`` (2,) m, ``radius`` m (dashed line).
    ``wind_profile``: dict ``{"t": s, "z": m, "u": (T, nz), "v": (T, nz)}`` or an xarray
    Dataset with u, v on (time, z); ``wind_profile_along`` builds it from the true wind at the
    agent's horizontal position. Its direction (toward, degrees clockwise from north) is the
    altitude panel's background in the cyclic 'twilight' map. With ``show_bearing`` a thin
    strip above it shows, in the same colours, the bearing from the agent to the target: where
    the layer under the altitude line has the strip's colour, that layer carries the agent
    toward the target. ``u_max`` (m/s) draws the input bounds.
    """
    t = np.asarray(t_s, float).reshape(-1)
    p = np.asarray(x, float)
    uu = np.asarray(u, float).reshape(-1)
    th = t / HOUR
    d = np.linalg.norm(p[:, :2] - np.asarray(target, float)[None, :2], axis=1) / KM
    wt, wz, wu, wv = _profile_arrays(wind_profile)
    direction = wind_direction_deg(wu, wv)
    bearing = wind_direction_deg(np.asarray(target, float)[0] - p[:, 0], np.asarray(target, float)[1] - p[:, 1])
    bearing = np.where(d * KM > 1.0, bearing, np.nan)  # undefined on the target itself
    with S.style():
        fig = S.new_figure(S.COLUMN_WIDTH_IN, 3.8)
        axes = list(fig.subplots(3, 1, sharex=True, height_ratios=(1.5, 1.0, 1.0)))
        ax = axes[0]
        mesh = ax.pcolormesh(
            wt / HOUR,
            wz / KM,
            direction.T,
            cmap=S.CMAP_CYCLIC,
            vmin=0.0,
            vmax=360.0,
            shading="nearest",
            rasterized=True,
        )
        ax.plot(th, p[:, 2] / KM, color="k", lw=1.3, path_effects=_halo(2.6), label="Altitude")
        ax.set_ylabel("Altitude (km)")
        ax.set_ylim(wz[0] / KM, wz[-1] / KM)
        ax.yaxis.set_major_locator(MaxNLocator(nbins=4, steps=[1, 2, 2.5, 5, 10]))
        strip = None
        if show_bearing:
            strip = ax.inset_axes((0.0, 1.0, 1.0, 0.075), sharex=ax)
            strip.pcolormesh(
                _edges(th[: bearing.size]),
                [0.0, 1.0],
                bearing[None, :],
                cmap=S.CMAP_CYCLIC,
                vmin=0.0,
                vmax=360.0,
                shading="flat",
                rasterized=True,
            )
            strip.set_yticks([])
            strip.tick_params(axis="x", length=0, labelbottom=False)
            strip.text(
                0.006,
                0.5,
                "bearing to target",
                transform=strip.transAxes,
                fontsize=6,
                ha="left",
                va="center",
                path_effects=_halo(1.8),
            )
        cb = fig.colorbar(mesh, ax=ax, location="top", aspect=35, pad=0.1 if show_bearing else 0.02, fraction=0.08)
        cb.set_ticks([0, 90, 180, 270, 360])
        cb.set_ticklabels(["0° N", "90° E", "180° S", "270° W", "360° N"])
        cb.ax.tick_params(length=2, pad=1)
        cb.set_label("Wind direction at the agent (blowing toward, ° clockwise from N)", labelpad=2)

        ax = axes[1]
        n = min(uu.size, th.size - 1)
        ax.stairs(uu[:n], th[: n + 1], color=S.PALETTE[0], lw=1.0, baseline=None)
        ax.axhline(0.0, color="0.6", lw=0.5)
        if u_max is not None:
            for s in (-1, 1):
                ax.axhline(s * float(u_max), color="0.4", lw=0.6, ls=":")
            ax.set_ylim(-1.15 * float(u_max), 1.15 * float(u_max))
        ax.set_ylabel("$u_z$ (" + S.U_MPS + ")")
        ax.grid(True, axis="y")

        ax = axes[2]
        ax.plot(th[: d.size], d, color=S.PALETTE[1])
        if radius is not None:
            ax.axhline(float(radius) / KM, color=S.C_RADIUS, ls="--", lw=0.9, label=f"Radius {float(radius) / KM:g} km")
            ax.legend(loc="best")
        ax.set_ylabel("Distance (km)")
        ax.set_ylim(bottom=0)
        ax.set_xlabel("Time (h)")
        ax.set_xlim(th[0], th[-1])
        ax.grid(True, axis="y")
        fig.align_ylabels(axes)
    return S.save(fig, path, return_fig)


# --------------------------------------------------------------------------------------------
# 5. POD energy spectrum


def plot_energy_spectrum(
    energies_or_spectrum, path, n_kept=None, *, max_modes: int | None = None, return_fig: bool = False
):
    """POD eigenvalue per mode (m^2/s^2, log scale) and cumulative energy fraction (%).

    ``energies_or_spectrum``: an array of eigenvalues (largest first) or a ``ModalBasis`` (its
    full ``spectrum`` when stored, else its kept ``energies``; ``n_kept`` then defaults to its
    number of modes). Kept modes are filled, discarded ones hollow; a dashed line marks r.
    ``max_modes``: show at most this many modes (default: all with non-zero energy).
    """
    if hasattr(energies_or_spectrum, "energies"):
        b = energies_or_spectrum
        lam = np.asarray(b.spectrum if b.spectrum is not None else b.energies, float)
        n_kept = b.n_modes if n_kept is None else n_kept
    else:
        lam = np.asarray(energies_or_spectrum, float).reshape(-1)
    lam = np.clip(lam, 0.0, None)
    total = lam.sum()
    if total <= 0:
        raise ValueError("plot_energy_spectrum: the spectrum has no positive energy")
    n_show = int(np.count_nonzero(lam > 0)) if max_modes is None else min(int(max_modes), lam.size)
    n_show = max(n_show, min(int(n_kept or 0), lam.size), 1)
    idx = np.arange(1, n_show + 1)
    e = lam[:n_show]
    cum = 100.0 * np.cumsum(lam)[:n_show] / total
    kept = idx <= (n_kept if n_kept is not None else n_show)
    dense = n_show > 60
    ms = 3.0 if n_show <= 30 else 2.2
    with S.style():
        fig = S.new_figure(S.COLUMN_WIDTH_IN, 2.6)
        ax_e, ax_c = fig.subplots(2, 1, sharex=True)
        pos = e > 0
        ax_e.semilogy(idx[pos], e[pos], color="0.6", lw=0.7, zorder=1)
        ax_e.plot(idx[kept & pos], e[kept & pos], "o", ms=ms, color=S.PALETTE[0], label="Kept", zorder=3)
        if np.any(~kept & pos) and not dense:
            ax_e.plot(
                idx[~kept & pos],
                e[~kept & pos],
                "o",
                ms=ms,
                mfc="white",
                mec="0.45",
                mew=0.6,
                label="Discarded",
                zorder=2,
            )
        elif np.any(~kept & pos):
            ax_e.plot([], [], color="0.6", lw=0.7, label="Discarded")
        ax_e.set_ylabel(r"$\lambda_i$ (" + S.U_MS2 + ")")
        ax_e.grid(True, which="major")
        ax_c.plot(idx, cum, "-", color="0.6", lw=0.7, zorder=1)
        ax_c.plot(idx[kept], cum[kept], "-o", color=S.PALETTE[0], ms=ms * 0.8, zorder=2)
        if not dense:
            ax_c.plot(idx[~kept], cum[~kept], "o", ms=ms * 0.8, mfc="white", mec="0.45", mew=0.6, zorder=2)
        ax_c.set_ylabel("Cumulative energy (%)")
        ax_c.set_xlabel("Mode index $i$")
        ax_c.set_ylim(min(cum[0], 100.0) - 5.0 if cum[0] < 95 else 90.0, 102.0)
        ax_c.grid(True)
        if dense:
            ax_c.set_xscale("log")
            ax_c.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        lo_x, hi_x = (0.8, n_show * 1.15) if dense else (0.5, n_show + 0.5)
        if n_kept is not None and n_kept >= 1:
            k = int(min(n_kept, n_show))
            for a in (ax_e, ax_c):
                a.axvline(k + 0.5, color=S.C_TARGET, ls="--", lw=0.8)
            frac = 100.0 * lam[: int(n_kept)].sum() / total
            if dense:
                right = np.log(k + 0.5) - np.log(lo_x) > 0.6 * (np.log(hi_x) - np.log(lo_x))
            else:
                right = k + 0.5 > 0.6 * (n_show + 0.5)
            dec = 1
            while dec < 6 and frac < 100.0 and round(frac, dec) >= 100.0:
                dec += 1
            ax_c.annotate(
                f"$r$ = {int(n_kept)}: {frac:.{dec}f} %",
                xy=(k + 0.5, 0.5 * (cum[0] + 100.0)),
                xytext=(-4 if right else 4, 0),
                textcoords="offset points",
                fontsize=7,
                color=S.C_TARGET,
                ha="right" if right else "left",
                va="center",
                path_effects=_halo(2.0),
            )
            ax_e.legend(loc="upper right")
        ax_c.set_xlim(lo_x, hi_x)
        if n_show <= 30:
            ax_c.xaxis.get_major_locator().set_params(integer=True)
        fig.align_ylabels((ax_e, ax_c))
    return S.save(fig, path, return_fig)


# --------------------------------------------------------------------------------------------
# 6. forecast skill


def _skill_tables(df_or_dict) -> dict[str, pd.DataFrame]:
    if isinstance(df_or_dict, Mapping):
        return {str(k): pd.DataFrame(v) for k, v in df_or_dict.items()}
    df = pd.DataFrame(df_or_dict)
    if "model" in df.columns:
        return {str(k): g for k, g in df.groupby("model", sort=False)}
    return {"Model": df}


def plot_forecast_skill(df_or_dict, path, *, return_fig: bool = False):
    """Forecast RMSE (m/s) vs lead time (h): one solid line per model, persistence dashed.

    Input: a ``forecast_skill`` DataFrame (columns lead_h, model_rmse_mps, persistence_rmse_mps),
    a dict ``{model name: DataFrame}``, or one long DataFrame with a ``model`` column. Models on
    the same basis share one persistence curve (drawn once, black); otherwise each model's
    persistence is dashed in its colour.
    """
    tables = _skill_tables(df_or_dict)
    pers = [np.asarray(t["persistence_rmse_mps"], float) for t in tables.values()]
    shared = all(p.shape == pers[0].shape and np.allclose(p, pers[0], rtol=1e-9, atol=1e-12) for p in pers)
    with S.style():
        fig = S.new_figure(S.COLUMN_WIDTH_IN, 2.0)
        ax = fig.add_subplot()
        for i, (name, tb) in enumerate(tables.items()):
            c = S.PALETTE[i % len(S.PALETTE)]
            lead = np.asarray(tb["lead_h"], float)
            ax.plot(lead, np.asarray(tb["model_rmse_mps"], float), "-o", color=c, ms=2.5, label=name)
            if not shared:
                ax.plot(lead, np.asarray(tb["persistence_rmse_mps"], float), "--", color=c, label=f"{name} persistence")
        if shared:
            first = next(iter(tables.values()))
            ax.plot(np.asarray(first["lead_h"], float), pers[0], "--", color="k", label="Persistence")
        ax.set_xlabel("Lead time (h)")
        ax.set_ylabel("Forecast RMSE (" + S.U_MPS + ")")
        ax.set_ylim(bottom=0)
        ax.set_xlim(left=0)
        ax.grid(True)
        ax.legend(loc="best")
    return S.save(fig, path, return_fig)


# --------------------------------------------------------------------------------------------
# 7. sweep


def plot_sweep(
    df,
    x: str = "horizon_h",
    metrics=("d_f_km", "twr50", "u_rms_mps", "runtime_s"),
    hue=None,
    path=None,
    *,
    categorical: bool | None = None,
    return_fig: bool = False,
):
    """Small multiples of sweep metrics against ``x``: mean ± SEM over repeated rows (seeds).

    ``df`` one row per run with column ``x``, the ``metrics`` and optionally ``hue`` (one
    colour per value). Rows sharing (hue, x) are averaged; error bars are the standard error
    of the mean, SEM = std (ddof = 1) / sqrt(n), shown where there are at least two rows.

    A numeric ``x`` (a horizon, a mode count) is a trend: the means of each hue are joined by
    a line. A categorical ``x`` (``planner=sqp,rti``; ``categorical=None`` decides: any value
    that is not a number, or ``x == "seed"``, whose values are replicates, not a trend) is not:
    each category gets a marker at its mean with its SEM bar and no line, the runs themselves
    as small hollow dots beside it, and hues side by side within the category.
    """
    if path is None:
        raise TypeError("plot_sweep: path is required")
    df = pd.DataFrame(df)
    metrics = list(metrics)
    missing = [c for c in [x, *metrics] + ([hue] if hue else []) if c not in df.columns]
    if missing:
        raise KeyError(f"plot_sweep: columns {missing} not in the sweep table (have {list(df.columns)})")
    numeric_x = pd.to_numeric(df[x], errors="coerce")
    if categorical is None:
        categorical = bool(numeric_x.isna().any()) or x == "seed"
    cats = None
    if categorical:  # positions 0..k-1, in numeric order when the values are numbers (seeds)
        labels = df[x].astype(str)
        uniq = labels.unique()
        num = pd.to_numeric(pd.Series(uniq), errors="coerce")
        cats = [str(c) for c in (uniq[np.argsort(num.to_numpy())] if num.notna().all() else sorted(uniq))]
        df = df.assign(**{x: labels.map({c: i for i, c in enumerate(cats)})})
    else:
        df = df.assign(**{x: numeric_x})
    groups = list(df.groupby(hue, sort=True)) if hue else [(None, df)]
    ncol = 1 if len(metrics) == 1 else 2
    nrow = int(np.ceil(len(metrics) / ncol))
    width = 0.5  # of a category's slot, shared by the hues
    with S.style():
        fig = S.new_figure(S.COLUMN_WIDTH_IN, 0.35 + 1.3 * nrow)
        axes = np.atleast_1d(fig.subplots(nrow, ncol, sharex=True, squeeze=False)).reshape(-1)
        for j, m in enumerate(metrics):
            ax = axes[j]
            for i, (hv, g) in enumerate(groups):
                st = g.groupby(x, sort=True)[m].agg(["mean", "std", "count"]).reset_index()
                n = np.asarray(st["count"], float)
                sem = np.asarray(st["std"].fillna(0.0), float) / np.sqrt(np.maximum(n, 1.0))
                err = np.where(n >= 2, sem, np.nan)
                c = S.PALETTE[i % len(S.PALETTE)]
                lab = None if hv is None else f"{S.label_for(hue).split(' (')[0]} = {hv}"
                xv = np.asarray(st[x], float)
                yv = np.asarray(st["mean"], float)
                if cats is not None:
                    shift = (i - (len(groups) - 1) / 2) * width / max(len(groups), 1)
                    xv = xv + shift
                    runs_x = np.asarray(g[x], float) + shift + 0.12 * width / max(len(groups), 1)
                    ax.plot(runs_x, np.asarray(g[m], float), "o", ms=2.0, mfc="none", mec=c, mew=0.5, alpha=0.6)
                ax.errorbar(
                    xv,
                    yv,
                    yerr=None if np.all(np.isnan(err)) else err,
                    fmt="o" if cats is not None else "-o",
                    ms=3.2 if cats is not None else 2.8,
                    color=c,
                    capsize=2.0 if cats is not None else 1.5,
                    elinewidth=0.8 if cats is not None else 0.6,
                    capthick=0.8 if cats is not None else 0.6,
                    label=lab,
                )
            ax.set_ylabel(S.label_for(m))
            ax.grid(True, axis="y" if cats is not None else "both")
            xs = np.unique(numeric_x.dropna())
            if cats is not None:
                ax.set_xticks(np.arange(len(cats)), cats)
                ax.set_xlim(-0.6, len(cats) - 0.4)
            elif 1 <= xs.size <= 8:
                ax.set_xticks(xs, [f"{v:g}" for v in xs])
            if j >= len(metrics) - ncol:
                ax.set_xlabel(S.label_for(x))
                ax.xaxis.set_tick_params(labelbottom=True)
        for ax in axes[len(metrics) :]:
            ax.set_visible(False)
        sizes = df.groupby([k for k in (hue, x) if k]).size()
        lo, hi = (int(sizes.min()), int(sizes.max())) if len(sizes) else (0, 0)
        note = "one run per point" if hi <= 1 else f"mean ± SEM over {lo if lo == hi else f'{lo}-{hi}'} runs"
        if cats is not None and hi > 1:
            note += " (dots: the runs)"
        if hue:
            h, lab = axes[0].get_legend_handles_labels()
            fig.legend(h, lab, loc="outside upper center", ncols=min(len(groups), 4), title=note)
        else:
            fig.suptitle(note)
    return S.save(fig, path, return_fig)
