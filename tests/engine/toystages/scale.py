"""values = src.values * factor, tile by tile on the input's layout (reads only its own block)."""

import time
from dataclasses import dataclass

from stages.contract import ArraySpec, Input, Plan, Stage

PARAMS_SCHEMA = "scale.schema.json"


@dataclass(frozen=True)
class Params:
    factor: float = 2.0
    sleep: float = 0.0


def plan(inputs, p):
    src = inputs["src"].arrays["values"]
    grid = tuple(-(-n // c) for n, c in zip(src.shape, src.chunks))
    spec = ArraySpec(shape=src.shape, dtype=src.dtype.name, chunks=src.chunks, kind="data", tile_axes=(0, 1))
    return Plan(arrays={"values": spec}, tiles=grid, attrs={"upstream_nx": inputs["src"].attrs["nx"]})


def kernel(tile, inputs, p):
    if p.factor < 0:
        raise RuntimeError("negative factor: a bug on purpose")
    if p.sleep:
        time.sleep(p.sleep)
    return {"values": inputs["src"].arrays["values"][tile.regions["values"]] * p.factor}


STAGE = Stage(name="toy_scale", version="1", params=Params, plan=plan, kernel=kernel, inputs=(Input("src"),))
