"""A stage whose plan splits an array into more chunks than tiles (an alignment bug)."""

from dataclasses import dataclass

import numpy as np

from stages.contract import ArraySpec, Plan, Stage

PARAMS_SCHEMA = "scale.schema.json"


@dataclass(frozen=True)
class Params:
    factor: float = 2.0
    sleep: float = 0.0


def plan(inputs, p):
    return Plan(arrays={"v": ArraySpec(shape=(16, 16), dtype="float32", chunks=(4, 16), tile_axes=(0,))},
                tiles=(2,))


def kernel(tile, inputs, p):
    return {"v": np.zeros(tile.shape("v"), "float32")}


STAGE = Stage(name="toy_badplan", version="1", params=Params, plan=plan, kernel=kernel)
