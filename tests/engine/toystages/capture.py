"""A hardware stage: 'captures' noise seeded by its capture id (a new id is a new capture)."""

import hashlib
from dataclasses import dataclass

import numpy as np

from stages.contract import ArraySpec, Plan, Stage

PARAMS_SCHEMA = "capture.schema.json"


@dataclass(frozen=True)
class Params:
    capture_id: str = "auto"
    fail: bool = False
    simulated: bool = False


def plan(inputs, p):
    return Plan(arrays={"frame": ArraySpec(shape=(4, 4), dtype="float32", chunks=(4, 4))},
                attrs={"capture_id": p.capture_id})


def kernel(tile, inputs, p):
    if p.fail:
        raise RuntimeError("device fault")
    seed = int(hashlib.sha256(p.capture_id.encode()).hexdigest()[:8], 16)
    return {"frame": np.random.default_rng(seed).random((4, 4)).astype("float32")}


def reproducible_id(p):
    """A simulated capture is reproducible: its id derives from its configuration."""
    return "sim-fixed" if p.simulated else None


STAGE = Stage(name="toy_capture", version="1", params=Params, plan=plan, kernel=kernel, hardware=True,
              capture_id=reproducible_id)
