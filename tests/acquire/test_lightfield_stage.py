"""The lightfield source stage: per-view tiles equal the readers, sources name every file read."""

import dataclasses
import json
from pathlib import Path

import jsonschema
import numpy as np
import pytest
import yaml

from stages.acquire import lightfield
from stages.acquire.dng import write_dng
from stages.contract import run_plan
from stages.scene import default_setup, render_lightfield, scenes

SCHEMA = Path(__file__).resolve().parents[2] / "data_schema" / "params" / "lightfield.schema.json"


@pytest.fixture(scope="module")
def rendered():
    sc = scenes.get("lambertian")
    b, f, zf = default_setup(sc, (32, 32))
    return render_lightfield(sc, grid=(5, 5), baseline=b, focal_length_px=f, resolution=(32, 32), focus_distance=zf)


def test_hci_stage_equals_read_hci_and_depth_follows_disparity(tmp_path, rendered):
    folder = lightfield.write_hci(tmp_path / "lf", rendered.lightfield, rendered.attrs, disparity=rendered.disparity)
    params = lightfield.Params(path=str(folder))
    node = run_plan(lightfield.STAGE, {}, params)
    ref = lightfield.read_hci(folder)
    np.testing.assert_array_equal(node.arrays["lightfield"][:], ref.lightfield)
    np.testing.assert_array_equal(node.arrays["disparity"][:], rendered.disparity)
    # Eq. 6.3: Z = 1 / (d / (f_px·b) + 1/Z_f) recovers the rendered depth.
    np.testing.assert_allclose(node.arrays["depth"][:], rendered.depth, rtol=1e-5)
    for key in ("grid", "resolution", "channels", "disparity_range"):
        assert node.attrs[key] == ref.attrs[key]
    assert node.attrs["format"] == "hci"
    json.dumps(node.attrs)
    files = lightfield.sources(params)
    assert len(files) == 51 and str(folder / "parameters.cfg") in files
    assert str(folder / "input_Cam024.png") in files and str(folder / "gt_disp_lowres_Cam012.pfm") in files


def test_hci_stage_with_centre_disparity_only_fills_nan(tmp_path, rendered):
    folder = lightfield.write_hci(tmp_path / "lf", rendered.lightfield, rendered.attrs,
                                  disparity=rendered.disparity[2, 2])
    node = run_plan(lightfield.STAGE, {}, lightfield.Params(path=str(folder), format="hci"))
    d = node.arrays["disparity"][:]
    np.testing.assert_array_equal(d[2, 2], rendered.disparity[2, 2])
    assert np.isnan(d[0, 0]).all() and np.isnan(node.arrays["depth"][1, 3]).all()


def test_raw_folder_stage(tmp_path):
    rgb = np.array([0.3, 0.2, 0.1])
    b = np.empty((24, 32))
    b[0::2, 0::2], b[0::2, 1::2], b[1::2, 0::2], b[1::2, 1::2] = rgb[0], rgb[1], rgb[1], rgb[2]
    for k in range(4):
        write_dng(tmp_path / f"frame_{k:05d}.dng", np.rint(b * (k + 1) * 65535 / 4).astype(np.uint16))
    (tmp_path / "lightfield.yaml").write_text(yaml.safe_dump({
        "grid": [2, 2], "baseline": "5 mm", "focal_length_px": 30, "focus_distance": 1.5,
        "disparity_range": [-0.5, 0.5]}))
    params = lightfield.Params(path=str(tmp_path), demosaic="linear", white_balance="none", color_space="raw")
    node = run_plan(lightfield.STAGE, {}, params)
    lf = node.arrays["lightfield"][:]
    assert lf.shape == (2, 2, 24, 32, 3) and "disparity" not in node.arrays
    for k in range(4):
        np.testing.assert_allclose(lf[k // 2, k % 2], np.broadcast_to(rgb * (k + 1) / 4, (24, 32, 3)), atol=1e-4)
    assert node.attrs["baseline"] == pytest.approx(0.005) and node.attrs["format"] == "raw"
    assert len(lightfield.sources(params)) == 5


def test_folder_stage_refuses_a_view_of_the_wrong_size(tmp_path, rendered):
    from stages.imageio import write_image

    for k in range(4):
        write_image(tmp_path / f"v{k}.exr", rendered.lightfield[0, k] if k != 3 else rendered.lightfield[0, 0, :16])
    (tmp_path / "lightfield.yaml").write_text(yaml.safe_dump({
        "grid": [2, 2], "baseline": 0.01, "focal_length_px": 30, "focus_distance": 1.5, "disparity_range": [0, 1]}))
    with pytest.raises(lightfield.LightFieldFileError, match=r"v3.exr: view is 16×32 pixels.*expected 32×32 pixels"):
        run_plan(lightfield.STAGE, {}, lightfield.Params(path=str(tmp_path)))


def test_schema_matches_params():
    schema = json.loads(SCHEMA.read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    defaults = dataclasses.asdict(lightfield.Params())
    assert set(schema["properties"]) == set(defaults)
    for name, prop in schema["properties"].items():
        assert prop["default"] == defaults[name], name
    jsonschema.validate({"path": "x", "white_balance": [2, 1, 1.5]}, schema)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({"white_balance": "daylight"}, schema)


@pytest.mark.parametrize("kw, match", [({"format": "zip"}, "format"), ({"demosaic": "magic"}, "demosaic"),
                                       ({"white_balance": [1, 2]}, "white_balance"),
                                       ({"color_space": "xyz"}, "color_space")])
def test_bad_params(kw, match):
    with pytest.raises(ValueError, match=match):
        lightfield.Params(**kw)


def test_empty_or_missing_path(tmp_path):
    with pytest.raises(ValueError, match="lightfield.path is empty"):
        lightfield.sources(lightfield.Params())
    with pytest.raises(lightfield.LightFieldFileError, match="no such light-field folder"):
        lightfield.plan({}, lightfield.Params(path=str(tmp_path / "none")))
