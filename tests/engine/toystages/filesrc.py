"""A source stage reading a .npy file (one tile); the file's bytes enter the cache key."""

from dataclasses import dataclass

import numpy as np

from stages.contract import ArraySpec, Plan, Stage

PARAMS_SCHEMA = "filesrc.schema.json"


@dataclass(frozen=True)
class Params:
    path: str = "data.npy"
    shape: tuple = (4, 4)

    def __post_init__(self):
        object.__setattr__(self, "shape", tuple(self.shape))


def plan(inputs, p):
    return Plan(arrays={"values": ArraySpec(shape=p.shape, dtype="float64", chunks=p.shape, kind="depth")})


def kernel(tile, inputs, p):
    return {"values": np.load(p.path).reshape(p.shape)}


STAGE = Stage(name="toy_filesrc", version="1", params=Params, plan=plan, kernel=kernel,
              sources=lambda p: [p.path])
