"""A source stage: values[y, x] = offset + scale * (y * nx + x), tiled, with optional sleep per tile."""

import time
from dataclasses import dataclass

import numpy as np

from stages.contract import ArraySpec, Plan, Stage

PARAMS_SCHEMA = "ramp.schema.json"


@dataclass(frozen=True)
class Params:
    shape: tuple = (32, 32)
    tile: tuple = (8, 8)
    offset: float = 0.0
    scale: float = 1.0
    sleep: float = 0.0
    dtype: str = "float32"
    kind: str = "data"

    def __post_init__(self):
        object.__setattr__(self, "shape", tuple(self.shape))
        object.__setattr__(self, "tile", tuple(self.tile))
        if self.offset == 13.0:
            raise ValueError("offset: 13 is unlucky; choose another offset")


def plan(inputs, p):
    grid = tuple(-(-n // t) for n, t in zip(p.shape, p.tile))
    spec = ArraySpec(shape=p.shape, dtype=p.dtype, chunks=p.tile, kind=p.kind, tile_axes=(0, 1),
                     attrs={"units": "m"})
    return Plan(arrays={"values": spec}, tiles=grid, attrs={"nx": p.shape[1], "scale": p.scale})


def kernel(tile, inputs, p):
    ys, xs = tile.regions["values"]
    y, x = np.mgrid[ys, xs]
    if p.sleep:
        time.sleep(p.sleep)
    values = p.offset + p.scale * (y * p.shape[1] + x)
    if np.dtype(p.dtype).kind == "c":
        values = values * np.exp(1j * 0.1 * x)
    return {"values": values.astype(p.dtype)}


STAGE = Stage(name="toy_ramp", version="1", params=Params, plan=plan, kernel=kernel,
              description="ramp test source")
