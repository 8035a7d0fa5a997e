"""Every owned stage's Params and JSON Schema agree (fields, defaults) and the schema is valid."""

import dataclasses
import importlib
import json
from pathlib import Path

import jsonschema
import pytest

ROOT = Path(__file__).resolve().parents[2]
STAGES = ["inverse", "phase_depth", "composite", "cutout", "compress", "relight"]


def _norm(v):
    return [_norm(x) for x in v] if isinstance(v, (tuple, list)) else v


@pytest.mark.parametrize("name", STAGES)
def test_params_match_schema(name):
    mod = importlib.import_module(f"stages.{name}")
    schema = json.loads((ROOT / "data_schema" / "params" / f"{mod.STAGE.name}.schema.json").read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    fields = {f.name: f for f in dataclasses.fields(mod.Params)}
    assert set(fields) == set(schema["properties"])
    defaults = dataclasses.asdict(mod.Params())
    for key, prop in schema["properties"].items():
        assert _norm(prop["default"]) == _norm(defaults[key]), key
    jsonschema.validate({k: _norm(v) for k, v in defaults.items()}, schema)
