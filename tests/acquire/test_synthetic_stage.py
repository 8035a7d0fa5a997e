"""The synthetic_lightfield source stage: tiles per view, identical to render_lightfield, schema in sync."""

import dataclasses
import json
from pathlib import Path

import jsonschema
import numpy as np
import pytest

from stages.acquire import synthetic
from stages.contract import run_plan
from stages.scene import default_setup, render_lightfield, scenes

SCHEMA = Path(__file__).resolve().parents[2] / "data_schema" / "params" / "synthetic_lightfield.schema.json"


def test_stage_output_equals_render_lightfield():
    params = synthetic.Params(scene="two_planes", grid=[5, 5], resolution=[32, 32], supersample=1, seed=3)
    node = run_plan(synthetic.STAGE, {}, params)
    sc = scenes.get("two_planes", seed=3)
    b, f, zf = default_setup(sc, (32, 32))
    ref = render_lightfield(sc, grid=(5, 5), baseline=b, focal_length_px=f, resolution=(32, 32), focus_distance=zf)
    np.testing.assert_array_equal(node.arrays["lightfield"][:], ref.lightfield)
    np.testing.assert_array_equal(node.arrays["disparity"][:], ref.disparity)
    np.testing.assert_array_equal(node.arrays["depth"][:], ref.depth)
    for key in ("grid", "resolution", "baseline", "focal_length_px", "focus_distance", "disparity_range", "channels"):
        assert node.attrs[key] == ref.attrs[key], key
    assert node.attrs["scene"] == "two_planes" and node.attrs["channels"] == 3
    json.dumps(node.attrs)  # JSON-serialisable


def test_plan_tiles_one_view_each_and_explicit_cameras():
    params = synthetic.Params(scene="plane", scene_options={"depth": 1.25}, grid=(3, 4), resolution=(8, 12),
                              baseline=0.05, focal_length_px=40.0, focus_distance=2.5, supersample=1)
    plan = synthetic.plan({}, params)
    assert plan.tiles == (3, 4) and not plan.alignment_errors()
    assert plan.arrays["lightfield"].chunks == (1, 1, 8, 12, 3)
    d = 40.0 * 0.05 * (1 / 1.25 - 1 / 2.5)
    assert plan.attrs["disparity_range"] == pytest.approx([d, d], abs=1e-6)
    node = run_plan(synthetic.STAGE, {}, params)
    np.testing.assert_allclose(node.arrays["disparity"][:], d, atol=1e-6)


def test_schema_matches_the_params_dataclass():
    schema = json.loads(SCHEMA.read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    fields = {f.name: f for f in dataclasses.fields(synthetic.Params)}
    assert set(schema["properties"]) == set(fields)
    defaults = dataclasses.asdict(synthetic.Params())
    for name, prop in schema["properties"].items():
        default = defaults[name]
        assert prop["default"] == (list(default) if isinstance(default, tuple) else default), name
    jsonschema.validate({k: prop["default"] for k, prop in schema["properties"].items()}, schema)
    assert schema["properties"]["scene"]["enum"] == scenes.names()
    assert schema["properties"]["baseline"]["x-unit"] == "m"


@pytest.mark.parametrize("kw, match", [
    ({"grid": (0, 3)}, "grid"), ({"resolution": (8,)}, "resolution"), ({"baseline": -0.1}, "baseline"),
    ({"supersample": 0}, "supersample"), ({"scene": "nope"}, "scene"), ({"scene_options": {"seed": 1}}, "seed"),
    ({"scene": "plane", "scene_options": {"colour": "red"}}, "scene_options.*bad options"),
    ({"scene": "two_planes", "scene_options": {"near": 3.0, "far": 2.0}}, "near"),
])
def test_bad_params_are_refused(kw, match):
    with pytest.raises(ValueError, match=match):
        synthetic.Params(**kw)
