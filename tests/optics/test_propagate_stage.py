"""The ``propagate`` stage: plan/kernel through run_plan, schema in step with Params."""

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from stages.contract import NodeView, run_plan
from stages.optics.propagate import propagate
from stages.propagate import STAGE, Params

SCHEMA = Path(__file__).resolve().parents[2] / "data_schema" / "params" / "propagate.schema.json"


def hologram_node():
    rng = np.random.default_rng(0)
    f = (rng.standard_normal((2, 3, 64, 64)) + 1j * rng.standard_normal((2, 3, 64, 64)))
    attrs = {"pitch": 8e-6, "wavelengths": [633e-9, 532e-9, 473e-9], "shape": [64, 64], "z": 0.0}
    return NodeView.from_numpy({"field": f.astype(np.complex64)}, attrs), f


def test_schema_matches_params():
    schema = json.loads(SCHEMA.read_text())
    fields = {f.name: f.default for f in dataclasses.fields(Params)}
    assert set(schema["properties"]) == set(fields)
    for name, default in fields.items():
        d = schema["properties"][name]["default"]
        assert (list(default) if isinstance(default, tuple) else default) == d
    jsonschema = pytest.importorskip("jsonschema")
    jsonschema.Draft202012Validator.check_schema(schema)
    jsonschema.validate(json.loads(json.dumps(STAGE.default_params())), schema)


def test_stage_propagates_each_plane_with_its_wavelength():
    node, f = hologram_node()
    params = Params(distance=0.04, method="asm", offset=[0.0, 0.0])
    out = run_plan(STAGE, {"field": node}, params)
    got = out.arrays["field"][...]
    assert got.shape == f.shape and got.dtype == np.complex64
    for k in range(2):
        for c, lam in enumerate(node.attrs["wavelengths"]):
            ref = propagate(f[k, c].astype(np.complex64), pitch=8e-6, wavelength=lam,
                            distance=0.04, method="asm")
            np.testing.assert_allclose(got[k, c], ref, atol=1e-6)
    assert out.attrs["z"] == pytest.approx(0.04)
    assert STAGE.plan({"field": node}, params).tiles == (2, 3)


def test_stage_rejects_mismatched_wavelengths():
    node, _ = hologram_node()
    node.attrs["wavelengths"] = [633e-9]
    with pytest.raises(ValueError, match="wavelengths"):
        run_plan(STAGE, {"field": node}, Params(distance=0.01))
    with pytest.raises(ValueError, match="method"):
        Params(method="nope")


def test_stage_refuses_undersampled_grid_at_plan_time():
    node, _ = hologram_node()
    with pytest.raises(ValueError, match=r"distance=0.001 m is too short for method 'rs'"):
        STAGE.plan({"field": node}, Params(distance=1e-3, method="rs"))
    with pytest.raises(ValueError, match=r"use padding >= "):
        STAGE.plan({"field": node}, Params(distance=0.5, method="fourier_shift"))
