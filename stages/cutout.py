"""Stage "cutout": remove rectangular regions of a hologram, with apodized edges (thesis Sect. 6.4).

"Every point of the scene has an influence on every pixel of the hologram as long as it is
not occluded", so a hologram with parts cut out still renders every view whose aperture sees
some of the rest; "artifacts can occur if the cut out parts are not apodized, since high
intensity differences can lead to ringing". The transmission is 0 inside each rectangle and
rises to 1 over ``apodization_width`` outside it along a raised cosine; 0 width is a hard cut.

Input ``hologram`` (``field`` [k, c, y, x]); output the same node format, tiled over rows,
with attrs ``cutouts`` and ``apodization_width`` added and ``kept_fraction`` (mean
transmission).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stages.contract import ArraySpec, Input, Plan, Stage


@dataclass(frozen=True)
class Params:
    """Rectangles [x0, x1, y0, y1] (metres, hologram coordinates) and the edge width (m)."""

    regions: tuple = ()
    apodization_width: float = 0.0
    rows_per_tile: int = 512

    def __post_init__(self):
        regions = tuple(tuple(float(v) for v in r) for r in self.regions)
        for r in regions:
            if len(r) != 4 or r[0] >= r[1] or r[2] >= r[3]:
                raise ValueError(f"cutout.regions: {list(r)} must be [x0, x1, y0, y1] with x0 < x1 and y0 < y1 (m)")
        object.__setattr__(self, "regions", regions)
        if self.apodization_width < 0:
            raise ValueError(f"cutout.apodization_width={self.apodization_width} m must be >= 0")
        if self.rows_per_tile < 1:
            raise ValueError(f"cutout.rows_per_tile={self.rows_per_tile} must be >= 1")


def edge_profile(coords, lo, hi, width):
    """1 on [lo, hi), falling to 0 along a raised cosine over ``width`` outside it."""
    if width <= 0:
        return ((coords >= lo) & (coords < hi)).astype(np.float64)
    dist = np.maximum(lo - coords, coords - hi).clip(min=0.0)
    return np.where(dist < width, 0.5 * (1 + np.cos(np.pi * dist / width)), 0.0)


def transmission(shape, *, pitch, regions, apodization_width, row_offset=0, rows=None, step=1):
    """Transmission (rows, nx) float32 of the hologram with ``regions`` cut out.

    Sample [i, j] sits at ((i - ny/2) p, (j - nx/2) p); ``row_offset``/``rows`` select a slab;
    ``step`` > 1 evaluates every step-th sample only (for the kept fraction of huge holograms).
    """
    ny, nx = shape
    rows = ny if rows is None else rows
    y = (np.arange(row_offset, row_offset + rows, step) - ny / 2) * pitch
    x = (np.arange(0, nx, step) - nx / 2) * pitch
    t = np.ones((len(y), len(x)))
    for x0, x1, y0, y1 in regions:
        t *= 1 - edge_profile(y, y0, y1, apodization_width)[:, None] * edge_profile(x, x0, x1, apodization_width)[None, :]
    return t.astype(np.float32)


def _check(attrs, shape, params):
    pitch = float(attrs["pitch"])
    half_x, half_y = shape[1] * pitch / 2, shape[0] * pitch / 2
    for r in params.regions:
        if r[1] <= -half_x or r[0] >= half_x or r[3] <= -half_y or r[2] >= half_y:
            raise ValueError(f"cutout.regions: {list(r)} m lies outside the hologram "
                             f"(x, y in +-{half_x:.4g} x +-{half_y:.4g} m)")
    return pitch


def plan(inputs, params) -> Plan:
    holo = inputs["hologram"]
    field = holo.arrays["field"]
    shape = tuple(field.shape[-2:])
    pitch = _check(holo.attrs, shape, params)
    rows = min(params.rows_per_tile, shape[0])
    step = max(1, max(shape) // 1024)
    kept = float(transmission(shape, pitch=pitch, regions=params.regions, apodization_width=params.apodization_width,
                              step=step).mean()) if params.regions else 1.0
    attrs = dict(holo.attrs)
    attrs.update(cutouts=[list(r) for r in params.regions], apodization_width=params.apodization_width,
                 kept_fraction=kept)
    spec = ArraySpec(tuple(field.shape), "complex64", tuple(field.shape[:2]) + (rows, shape[1]), kind="wavefield",
                     tile_axes=(2,))
    return Plan(arrays={"field": spec}, tiles=(math.ceil(shape[0] / rows),), attrs=attrs)


def kernel(tile, inputs, params):
    holo = inputs["hologram"]
    field = holo.arrays["field"]
    region = tile.regions["field"]
    r0, r1 = region[2].start, region[2].stop
    t = transmission(tuple(field.shape[-2:]), pitch=float(holo.attrs["pitch"]), regions=params.regions,
                     apodization_width=params.apodization_width, row_offset=r0, rows=r1 - r0)
    return {"field": (field[:, :, r0:r1, :] * t).astype(np.complex64)}


STAGE = Stage(
    name="cutout",
    version="1",
    params=Params,
    plan=plan,
    kernel=kernel,
    inputs=(Input("hologram"),),
    description="Cut rectangular regions out of a hologram, edges apodized by a raised cosine (Sect. 6.4)",
)
