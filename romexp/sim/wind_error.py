"""A forecast error continuous in space, pressure and time: BLE 1.0.1's simplex-noise wind error.

The Balloon Learning Environment's true wind is its forecast plus this error
(``balloon_learning_environment.env.simplex_wind_noise``): per component (u, v) five harmonics,
each an OpenSimplex 4-D noise of (x km / sx + ox, y km / sy + oy, p Pa / sp + op, t h / st + ot)
with its own seed and offsets, summed with weights w_i and scaled by sqrt(sum w / sum w^2) / sum w
and by sqrt(1.02 / 0.0569). The pressure spacings (66-8500 Pa) are shorter than the strato
set's level spacing (1000 Pa), so the truth files, which sample this field at 10 levels, hold a
smoother field between their levels than the one BLE's balloons fly through; ``SimplexWindError``
evaluates it at the balloon's exact point instead (``romexp-ble --sim romexp --truth continuous``).

The noise itself is the ``opensimplex`` package (the same lattice and gradients as the
``opensimplex==0.3`` BLE pins, value for value; numba-compiled). What is written here is only
BLE's harmonic table and its weighting, which no library carries.

Coordinates: x east and y north of the station in BLE's km (``romexp.conventions``), p in Pa,
t in hours since the episode's start; the error in m/s.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

# (weight, x km, y km, pressure Pa, time h) spacings: BLE 1.0.1's _U/_V_COMPONENT_HARMONICS
U_HARMONICS: tuple[tuple[float, float, float, float, float], ...] = (
    (0.1445, 702.269, 2116.987, 2587.802, 245.0),
    (0.2766, 1483.570, 752.124, 646.208, 16.39),
    (0.2627, 276.810, 147.040, 587.702, 3.836),
    (0.2137, 10214.525, 1512.216, 965.629, 41.780),
    (0.1025, 181.286, 420.942, 8500.0, 245.0),
)
V_HARMONICS: tuple[tuple[float, float, float, float, float], ...] = (
    (0.2716, 1974.228, 2028.814, 713.697, 26.435),
    (0.2684, 699.738, 541.845, 632.116, 9.530),
    (0.2348, 217.750, 196.522, 686.825, 3.546),
    (0.1186, 47.500, 43.048, 66.553, 8.424),
    (0.1066, 3663.291, 232.023, 7499.741, 225.0),
)
NOISE_MAGNITUDE = math.sqrt(1.02 / 0.0569)  # BLE's: the raw OpenSimplex variance scaled to 1.02 (m/s)^2
MAX_SEED = 1634753849  # BLE draws each harmonic's seed uniformly below this


@dataclass(frozen=True)
class HarmonicDraw:
    """One harmonic's random part: its OpenSimplex seed and its (x, y, p, t) lattice offsets."""

    seed: int
    offsets: tuple[float, float, float, float]


class SimplexWindError:
    """The (u, v) error of one episode. ``draws`` = {"u": 5 HarmonicDraw, "v": 5 HarmonicDraw}: BLE's
    own (``from_record`` of what ``romexp-ble`` records at each start) reproduce BLE's truth; ``random``
    draws a new error of the same statistics."""

    def __init__(self, draws: Mapping[str, Sequence[HarmonicDraw]]):
        import opensimplex  # numba-compiled on first use (about 2 s, cached by numba)

        tables = {"u": U_HARMONICS, "v": V_HARMONICS}
        if sorted(draws) != ["u", "v"] or any(len(draws[c]) != len(tables[c]) for c in "uv"):
            raise ValueError(f"draws: need 'u' and 'v' with {len(U_HARMONICS)} harmonics each, got {draws!r}")
        self.draws = {c: tuple(draws[c]) for c in "uv"}
        self._gens = {c: [opensimplex.OpenSimplex(seed=int(d.seed)) for d in self.draws[c]] for c in "uv"}
        self._tables = tables
        self._scale = {
            c: NOISE_MAGNITUDE * math.sqrt(sum(h[0] for h in t) / sum(h[0] ** 2 for h in t)) / sum(h[0] for h in t)
            for c, t in tables.items()
        }

    @classmethod
    def random(cls, rng: np.random.Generator) -> SimplexWindError:
        def draw() -> HarmonicDraw:
            seed, (ox, oy, op, ot) = int(rng.integers(MAX_SEED)), rng.uniform(-1.0, 1.0, 4)
            return HarmonicDraw(seed, (float(ox), float(oy), float(op), float(ot)))

        return cls({c: [draw() for _ in U_HARMONICS] for c in "uv"})

    @classmethod
    def from_record(cls, record: dict) -> SimplexWindError:
        """From ``{"u": [[seed, ox, oy, op, ot], ...], "v": [...]}`` (``romexp-ble``'s starts file)."""
        try:
            draws = {
                c: [HarmonicDraw(int(r[0]), (float(r[1]), float(r[2]), float(r[3]), float(r[4]))) for r in record[c]]
                for c in "uv"
            }
        except (KeyError, TypeError, IndexError, ValueError) as e:
            raise ValueError(f"noise record: need u and v lists of [seed, ox, oy, op, ot] ({e})") from None
        return cls(draws)

    def record(self) -> dict:
        return {c: [[d.seed, *d.offsets] for d in self.draws[c]] for c in "uv"}

    def at(self, x_km: float, y_km: float, p_pa: float, t_h: float) -> np.ndarray:
        """The (u, v) error in m/s at one point (BLE's ``SimplexWindNoise.get_wind_noise``)."""
        out = np.zeros(2)
        for k, c in enumerate("uv"):
            s = 0.0
            for (w, sx, sy, sp, st), d, g in zip(self._tables[c], self.draws[c], self._gens[c], strict=True):
                o = d.offsets
                s += w * g.noise4(x_km / sx + o[0], y_km / sy + o[1], p_pa / sp + o[2], t_h / st + o[3])
            out[k] = s * self._scale[c]
        return out

    def grid(self, x_km: np.ndarray, y_km: np.ndarray, p_pa: np.ndarray, t_h: np.ndarray) -> np.ndarray:
        """The error on the product grid: (time, pressure, y, x, 2) in m/s."""
        axes = [np.asarray(a, float) for a in (x_km, y_km, p_pa, t_h)]
        out = np.zeros((axes[3].size, axes[2].size, axes[1].size, axes[0].size, 2))
        for k, c in enumerate("uv"):
            for (w, sx, sy, sp, st), d, g in zip(self._tables[c], self.draws[c], self._gens[c], strict=True):
                o = d.offsets
                n = g.noise4array(axes[0] / sx + o[0], axes[1] / sy + o[1], axes[2] / sp + o[2], axes[3] / st + o[3])
                out[..., k] += w * n  # noise4array(x, y, z, w) is indexed [w, z, y, x]
            out[..., k] *= self._scale[c]
        return out
