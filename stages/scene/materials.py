"""Surface materials: albedo textures and the Lambertian + Phong reflectance parameters.

A texture maps surface coordinates ``uv`` (metres, in the primitive's own
2-D parametrisation, see :mod:`stages.scene.geometry`) to a linear-RGB albedo
in [0, 1]. Textures are procedural and evaluated point-wise, so they alias
like any point-sampled signal; anti-aliasing comes from rendering with
``supersample > 1`` (a box filter over the pixel footprint).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numba
import numpy as np


def _rgb(value, name) -> tuple[float, float, float]:
    arr = np.broadcast_to(np.asarray(value, dtype=np.float64), (3,))
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ValueError(f"{name}={value!r} must be a finite, non-negative RGB triple (or one number)")
    return tuple(float(a) for a in arr)


@dataclass(frozen=True)
class Constant:
    """A uniform albedo ``color`` (linear RGB in [0, 1])."""

    color: tuple = (0.5, 0.5, 0.5)

    def __post_init__(self):
        object.__setattr__(self, "color", _rgb(self.color, "Constant.color"))

    def __call__(self, uv: np.ndarray) -> np.ndarray:
        return np.broadcast_to(np.asarray(self.color), (len(uv), 3)).copy()


@dataclass(frozen=True)
class Checker:
    """A checkerboard of squares of side ``size`` metres alternating ``colors``."""

    size: float = 0.1
    colors: tuple = ((0.1, 0.1, 0.1), (0.9, 0.9, 0.9))

    def __post_init__(self):
        if not self.size > 0:
            raise ValueError(f"Checker.size={self.size!r} must be > 0 metres")
        object.__setattr__(self, "colors", tuple(_rgb(c, "Checker.colors") for c in self.colors))

    def __call__(self, uv: np.ndarray) -> np.ndarray:
        cell = np.floor(uv[:, 0] / self.size) + np.floor(uv[:, 1] / self.size)
        odd = (cell.astype(np.int64) & 1).astype(bool)
        return np.where(odd[:, None], np.asarray(self.colors[1]), np.asarray(self.colors[0]))


@dataclass(frozen=True)
class Stripes:
    """Sinusoidal stripes of ``period`` metres along direction ``angle`` (radians from +u).

    ``albedo = c0 + (c1 - c0)·(1 + cos(2π·(uv·e)/period))/2`` with
    e = (cos angle, sin angle): band-limited, so it aliases only above the
    Nyquist rate of the pixel grid.
    """

    period: float = 0.05
    angle: float = 0.0
    colors: tuple = ((0.15, 0.15, 0.15), (0.85, 0.85, 0.85))

    def __post_init__(self):
        if not self.period > 0:
            raise ValueError(f"Stripes.period={self.period!r} must be > 0 metres")
        object.__setattr__(self, "colors", tuple(_rgb(c, "Stripes.colors") for c in self.colors))

    def __call__(self, uv: np.ndarray) -> np.ndarray:
        x = uv[:, 0] * np.cos(self.angle) + uv[:, 1] * np.sin(self.angle)
        w = 0.5 * (1.0 + np.cos(2.0 * np.pi * x / self.period))
        c0, c1 = np.asarray(self.colors[0]), np.asarray(self.colors[1])
        return c0 + (c1 - c0) * w[:, None]


def _hash01(ix: np.ndarray, iy: np.ndarray, seed: int) -> np.ndarray:
    """A deterministic uniform [0, 1) value per integer lattice point (splitmix64 mix)."""
    with np.errstate(over="ignore"):
        h = (ix.astype(np.uint64) * np.uint64(0x9E3779B97F4A7C15)
             ^ iy.astype(np.uint64) * np.uint64(0xC2B2AE3D27D4EB4F)
             ^ np.uint64((seed * 0x165667B19E3779F9 + 0x27D4EB2F165667C5) % 2**64))
        h ^= h >> np.uint64(30)
        h *= np.uint64(0xBF58476D1CE4E5B9)
        h ^= h >> np.uint64(27)
        h *= np.uint64(0x94D049BB133111EB)
        h ^= h >> np.uint64(31)
    return (h >> np.uint64(11)).astype(np.float64) / float(2**53)


#: Lattice period of :func:`value_noise` tables, cells (a power of two).
PERIOD = 128


@functools.lru_cache(maxsize=64)
def lattice(seed: int, octave: int, channels: int) -> np.ndarray:
    """Hashed lattice values, shape (channels, PERIOD, PERIOD), float64 in [0, 1) (read-only, cached)."""
    iy, ix = np.mgrid[0:PERIOD, 0:PERIOD]
    table = np.stack([_hash01(ix, iy, (seed * 7 + c) * 131 + octave) for c in range(channels)])
    table.setflags(write=False)
    return table


@numba.jit(nopython=True, nogil=True, cache=True)
def _value_noise(uv, tables, out):
    n_oct, n_ch, period = tables.shape[0], tables.shape[1], tables.shape[2]
    mask = period - 1
    for i in range(uv.shape[0]):
        for c in range(n_ch):
            out[i, c] = 0.0
        scale, weight, norm = 1.0, 1.0, 0.0
        for k in range(n_oct):
            px, py = uv[i, 0] * scale, uv[i, 1] * scale
            fx0, fy0 = np.floor(px), np.floor(py)
            fx, fy = px - fx0, py - fy0
            fx, fy = fx * fx * (3.0 - 2.0 * fx), fy * fy * (3.0 - 2.0 * fy)
            x0, y0 = np.int64(fx0) & mask, np.int64(fy0) & mask
            x1, y1 = (x0 + 1) & mask, (y0 + 1) & mask
            for c in range(n_ch):
                t = tables[k, c]
                top = t[y0, x0] + (t[y0, x1] - t[y0, x0]) * fx
                bottom = t[y1, x0] + (t[y1, x1] - t[y1, x0]) * fx
                out[i, c] += weight * (top + (bottom - top) * fy)
            norm += weight
            scale *= 2.0
            weight *= 0.5
        for c in range(n_ch):
            out[i, c] /= norm


def value_noise(uv: np.ndarray, tables: np.ndarray) -> np.ndarray:
    """Fractal value noise in [0, 1] at points ``uv`` (already divided by the coarsest spacing).

    ``tables[k]`` (from :func:`lattice`) holds octave k's lattice values, shape
    (octaves, channels, PERIOD, PERIOD); octave k has spacing ``2**-k`` and
    weight ``2**-k``. Values are interpolated with a smoothstep between lattice
    points, so the noise is continuous; each octave repeats every PERIOD of its
    cells (the periods differ, so the sum does not visibly repeat). Returns
    shape (N, channels).
    """
    uv = np.ascontiguousarray(uv, dtype=np.float64)
    out = np.empty((len(uv), tables.shape[1]))
    _value_noise(uv, tables, out)
    return out


@dataclass(frozen=True)
class Noise:
    """Fractal value noise between ``low`` and ``high`` albedo.

    Parameters
    ----------
    scale : float
        Coarsest feature size, metres (lattice spacing of the first octave).
    octaves : int
        Number of octaves, each half the spacing and half the weight.
    seed : int
        Selects the pattern.
    low, high : RGB
        Albedo at noise value 0 and 1.
    colored : bool
        If True each channel has its own noise pattern (colour texture);
        otherwise one pattern scales ``low → high`` (grey-level texture).
    contrast : float
        The noise value n is stretched as ``0.5 + contrast·(n − 0.5)`` and
        clipped to [0, 1]: value noise concentrates near 0.5, so a contrast
        of ~2 uses the whole ``low → high`` range.
    """

    scale: float = 0.1
    octaves: int = 4
    seed: int = 0
    low: tuple = (0.05, 0.05, 0.05)
    high: tuple = (0.95, 0.95, 0.95)
    colored: bool = True
    contrast: float = 2.0

    def __post_init__(self):
        if not self.scale > 0:
            raise ValueError(f"Noise.scale={self.scale!r} must be > 0 metres")
        if int(self.octaves) < 1:
            raise ValueError(f"Noise.octaves={self.octaves!r} must be >= 1")
        object.__setattr__(self, "low", _rgb(self.low, "Noise.low"))
        object.__setattr__(self, "high", _rgb(self.high, "Noise.high"))
        channels = 3 if self.colored else 1
        object.__setattr__(self, "_tables", np.stack([lattice(self.seed, k, channels)
                                                      for k in range(int(self.octaves))]))

    def __call__(self, uv: np.ndarray) -> np.ndarray:
        n = value_noise(uv / self.scale, self._tables)
        n = np.clip(0.5 + self.contrast * (n - 0.5), 0.0, 1.0)
        low, high = np.asarray(self.low), np.asarray(self.high)
        return low + (high - low) * n


@dataclass(frozen=True)
class Material:
    """Reflectance of a surface: Lambertian albedo texture plus a Phong lobe.

    Parameters
    ----------
    albedo : texture or RGB
        A texture (:class:`Constant`, :class:`Checker`, :class:`Stripes`,
        :class:`Noise`, or any callable ``uv (n, 2) -> rgb (n, 3)``) or an RGB
        triple (made a :class:`Constant`). Linear RGB in [0, 1].
    specular : float or RGB
        Phong specular coefficient k_s (0 = purely Lambertian).
    shininess : float
        Phong exponent n; the highlight lobe is ``k_s·max(0, r·v)**n``.

    Notes
    -----
    Reflected radiance (see :func:`stages.scene.lights.shade`):
    ``L = albedo·(ambient + Σ E_i cos θ_i) + k_s·Σ E_i max(0, r_i·v)^n``
    with r_i the mirror direction of light i about the normal and v the
    direction to the viewer (Phong 1975, doi:10.1145/360825.360839). The
    1/π of a physical Lambertian BRDF is folded into the light intensity.
    """

    albedo: object = (0.5, 0.5, 0.5)
    specular: object = 0.0
    shininess: float = 32.0

    def __post_init__(self):
        if not callable(self.albedo):
            object.__setattr__(self, "albedo", Constant(self.albedo))
        object.__setattr__(self, "specular", _rgb(self.specular, "Material.specular"))
        if not self.shininess > 0:
            raise ValueError(f"Material.shininess={self.shininess!r} must be > 0")

    @property
    def is_specular(self) -> bool:
        return any(s > 0 for s in self.specular)

