"""Unit strings to SI floats, driven by the params schema's x-unit."""

import math

import pytest

from pipeline.errors import WorkflowError
from pipeline.units import parse_quantity, to_si


@pytest.mark.parametrize("text, unit, expected", [
    ("633 nm", "m", 633e-9), ("8 um", "m", 8e-6), ("8µm", "m", 8e-6), ("50 mm", "m", 0.05),
    ("-3 mm", "m", -0.003), ("1.5", "m", 1.5), ("2e-3 m", "m", 2e-3), ("30 deg", "rad", math.pi / 6),
    ("5 mrad", "rad", 5e-3), (".5 cm", "m", 0.005),
])
def test_parse_quantity(text, unit, expected):
    assert parse_quantity(text, unit) == pytest.approx(expected, rel=1e-15)


@pytest.mark.parametrize("text, unit", [("30 deg", "m"), ("5 mm", "rad"), ("five mm", "m"), ("5 furlongs", "m")])
def test_parse_quantity_rejects_wrong_dimension_or_unit(text, unit):
    with pytest.raises(WorkflowError, match="p.x"):
        parse_quantity(text, unit, where="p.x")


def test_to_si_walks_nested_objects_and_arrays():
    schema = {"type": "object", "properties": {
        "distance": {"type": "number", "x-unit": "m"},
        "offset": {"type": "array", "items": {"type": "number", "x-unit": "m"}},
        "pair": {"type": "array", "prefixItems": [{"type": "number", "x-unit": "m"}, {"type": "string"}]},
        "lens": {"type": "object", "properties": {"focal_length": {"type": "number", "x-unit": "m"},
                                                   "tilt": {"type": "number", "x-unit": "rad"}}},
        "all": {"type": "array", "x-unit": "m"},
        "count": {"type": "integer"}, "ratio": {"type": "number"}, "name": {"type": "string"},
    }}
    value = {"distance": "50 mm", "offset": ["1 um", 2], "pair": ["3 nm", "3 nm"],
             "lens": {"focal_length": "20 mm", "tilt": "90 deg"}, "all": [["1 mm", "2 mm"]],
             "count": 3, "ratio": 2, "name": "5 mm"}
    out = to_si(value, schema)
    assert out["distance"] == pytest.approx(0.05)
    assert out["offset"] == [pytest.approx(1e-6), 2.0] and isinstance(out["offset"][1], float)
    assert out["pair"] == [pytest.approx(3e-9), "3 nm"]
    assert out["lens"] == {"focal_length": pytest.approx(0.02), "tilt": pytest.approx(math.pi / 2)}
    assert out["all"] == [[pytest.approx(1e-3), pytest.approx(2e-3)]]
    assert out["count"] == 3 and isinstance(out["count"], int)
    assert out["ratio"] == 2.0 and isinstance(out["ratio"], float)
    assert out["name"] == "5 mm"


def test_to_si_error_names_the_yaml_path():
    schema = {"type": "object", "properties": {"lens": {"type": "object", "properties": {
        "f": {"type": "array", "items": {"type": "number", "x-unit": "m"}}}}}}
    with pytest.raises(WorkflowError, match=r"stages\.r\.params\.lens\.f\[1\]: '2 deg' is not a length"):
        to_si({"lens": {"f": ["1 mm", "2 deg"]}}, schema, where="stages.r.params")
