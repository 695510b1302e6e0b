"""The one figure style of romexp, and the small helpers every figure uses.

Sized for IEEE two-column papers: ``COLUMN_WIDTH_IN`` (3.5 in) wide figures, 8 pt text, 7 pt
ticks and legends, serif (STIX, shipped with matplotlib) text and mathtext. Colour maps are
perceptually uniform: ``CMAP_SEQUENTIAL`` (viridis) for magnitudes, ``CMAP_CYCLIC``
(twilight) for directions; line colours are the colour-blind-safe Okabe-Ito palette.

Figures are bare ``matplotlib.figure.Figure`` objects on an Agg canvas (no pyplot, no global
backend state, safe in worker processes), saved with :func:`save` at ``DPI`` and closed unless the caller asks for them.
"""

from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path
from typing import Literal

import matplotlib as mpl
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.layout_engine import ConstrainedLayoutEngine
from matplotlib.rcsetup import cycler

COLUMN_WIDTH_IN = 3.5
DOUBLE_WIDTH_IN = 7.16
DPI = 200

CMAP_SEQUENTIAL = "viridis"
CMAP_CYCLIC = "twilight"

# Okabe-Ito, colour-blind safe
PALETTE = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#F0E442", "#000000")
C_PATH = "#000000"
C_TARGET = "#D62728"
C_RADIUS = "#1F5FBF"
C_BOX = "0.45"
C_TRACK = "0.72"
C_START = "#009E73"
C_END = "#D55E00"

RC: dict = {
    "font.family": "serif",
    "font.serif": ["STIXGeneral", "DejaVu Serif"],
    "mathtext.fontset": "stix",
    "font.size": 8,
    "axes.titlesize": 8,
    "axes.labelsize": 8,
    "xtick.labelsize": 7,
    "ytick.labelsize": 7,
    "legend.fontsize": 7,
    "legend.frameon": False,
    "legend.handlelength": 1.8,
    "figure.titlesize": 8,
    "axes.linewidth": 0.6,
    "lines.linewidth": 1.0,
    "lines.markersize": 3.5,
    "xtick.major.width": 0.6,
    "ytick.major.width": 0.6,
    "xtick.major.size": 2.5,
    "ytick.major.size": 2.5,
    "xtick.direction": "out",
    "ytick.direction": "out",
    "axes.grid": False,
    "grid.linewidth": 0.4,
    "grid.alpha": 0.5,
    "axes.prop_cycle": cycler(color=list(PALETTE)),
    "image.cmap": CMAP_SEQUENTIAL,
    "savefig.dpi": DPI,
    "savefig.bbox": "tight",
    "savefig.pad_inches": 0.02,
    "figure.dpi": DPI,
    "pdf.fonttype": 42,
    "ps.fonttype": 42,
}

# unit strings for axis labels (mathtext)
U_MPS = r"m s$^{-1}$"
U_MS2 = r"m$^{2}$ s$^{-2}$"


@contextmanager
def style():
    """Apply ``RC`` for the duration of a figure (rc is read when artists are created)."""
    with mpl.rc_context(RC):
        yield


def new_figure(
    width: float = COLUMN_WIDTH_IN,
    height: float = 2.4,
    layout: Literal["constrained", "compressed", "tight"] | None = "constrained",
) -> Figure:
    """A bare Figure (no pyplot) of the given size in inches; call inside ``style()``."""
    fig = Figure(figsize=(width, height), dpi=DPI, layout=layout)
    FigureCanvasAgg(fig)  # render with Agg whatever the session's pyplot backend is
    if layout in ("constrained", "compressed"):
        engine = fig.get_layout_engine()
        assert isinstance(engine, ConstrainedLayoutEngine)  # "compressed" is a ConstrainedLayoutEngine too
        engine.set(w_pad=0.01, h_pad=0.01, wspace=0.02, hspace=0.02)
    return fig


def save(fig: Figure, path, return_fig: bool = False, bbox_inches=None):
    """Write ``fig`` as PNG to ``path`` (parents created); return the Path, or (Path, fig).

    ``bbox_inches``: a callable ``fig -> Bbox`` (inches) evaluated after a draw, for figures
    whose tight box matplotlib overestimates (3-D axes); default: rc ``savefig.bbox`` (tight).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with mpl.rc_context(RC):
        kw = {}
        if callable(bbox_inches):
            fig.canvas.draw()
            kw["bbox_inches"] = bbox_inches(fig)
        fig.savefig(path, dpi=DPI, format="png", **kw)
    if return_fig:
        return path, fig
    fig.clf()
    return path


def label_for(name: str) -> str:
    """An axis label with units for a metric or config name (``*_km``, ``*_h``, ``*_mps``, ...)."""
    known = {
        "horizon_h": "Prediction horizon (h)",
        "d_f_km": r"$d_f$ (km)",
        "twr50": "TWR50 (fraction)",
        "u_rms_mps": r"$u_\mathrm{rms}$ (" + U_MPS + ")",
        "runtime_s": "Runtime (s)",
        "gamma_bar": r"$\bar{\gamma}$ (–)",
        "mean_dist_km": "Mean distance (km)",
        "min_dist_km": "Min. distance (km)",
        "field_rmse_mps": "Field RMSE (" + U_MPS + ")",
        "solve_p50_ms": "Solve time p50 (ms)",
        "solve_p95_ms": "Solve time p95 (ms)",
        "solve_max_ms": "Solve time max (ms)",
        "solver_failures": "Solver failures (count)",
        "n_modes": "Modes $r$",
        "noise_mps": "Sensor noise (" + U_MPS + ")",
        "n_sensors": "Sensors",
        "dt_min": r"$\Delta t$ (min)",
        "seed": "Seed",
    }
    if name in known:
        return known[name]
    units = (("_mps", U_MPS), ("_km", "km"), ("_ms", "ms"), ("_min", "min"), ("_h", "h"), ("_s", "s"), ("_m", "m"))
    for suffix, unit in units:
        if name.endswith(suffix):
            base = name[: -len(suffix)].replace("_", " ")
            return f"{base[:1].upper()}{base[1:]} ({unit})"
    return name.replace("_", " ")
