"""Light-field readers and write_hci: round trips through every layout, and every bad-input error."""

import configparser

import numpy as np
import pytest
import yaml

from stages.acquire.dng import write_dng
from stages.acquire.lightfield_formats import (LightFieldFileError, layout, linear_to_srgb, read_folder, read_hci,
                                               read_raw, srgb_to_linear, write_hci)
from stages.imageio import write_image
from stages.scene import default_setup, render_lightfield, scenes

GRID, RES = (5, 5), (32, 32)


@pytest.fixture(scope="module")
def rendered():
    sc = scenes.get("two_planes")
    b, f, zf = default_setup(sc, RES)
    return render_lightfield(sc, grid=GRID, baseline=b, focal_length_px=f, resolution=RES, focus_distance=zf)


def _srgb8(x):
    """What an 8-bit sRGB PNG holds for linear x, decoded back to linear."""
    return srgb_to_linear(np.rint(linear_to_srgb(x) * 255) / 255)


def test_srgb_transfer_functions_invert():
    x = np.linspace(0, 1, 1001)
    np.testing.assert_allclose(srgb_to_linear(linear_to_srgb(x)), x, atol=1e-6)
    assert linear_to_srgb(0.0031308) == pytest.approx(12.92 * 0.0031308)


def test_hci_round_trip(tmp_path, rendered):
    write_hci(tmp_path / "lf", rendered.lightfield, rendered.attrs, disparity=rendered.disparity)
    names = sorted(p.name for p in (tmp_path / "lf").iterdir())
    assert "input_Cam000.png" in names and "input_Cam024.png" in names and "parameters.cfg" in names
    lf = read_hci(tmp_path / "lf")
    # 8-bit sRGB quantisation: exactly the decoded codes, within 0.005 of the linear original.
    np.testing.assert_allclose(lf.lightfield, _srgb8(rendered.lightfield), atol=1e-6)
    assert np.abs(lf.lightfield - rendered.lightfield).max() < 0.005
    np.testing.assert_array_equal(lf.disparity, rendered.disparity)
    for key in ("grid", "resolution", "channels"):
        assert lf.attrs[key] == rendered.attrs[key]
    for key in ("baseline", "focal_length_px", "focus_distance"):
        assert lf.attrs[key] == pytest.approx(rendered.attrs[key], rel=1e-12)
    assert lf.attrs["disparity_range"] == pytest.approx(rendered.attrs["disparity_range"], rel=1e-12)
    assert len(lf.files) == 1 + 25 + 25


def test_hci_official_layout_with_centre_disparity_only(tmp_path, rendered):
    write_hci(tmp_path / "lf", rendered.lightfield, rendered.attrs, disparity=rendered.disparity[2, 2])
    cfg = configparser.ConfigParser()
    cfg.read(tmp_path / "lf" / "parameters.cfg")
    # The benchmark's conversion: f_px = focal_length_mm / sensor_size_mm · max(w, h).
    f_px = float(cfg["intrinsics"]["focal_length_mm"]) / float(cfg["intrinsics"]["sensor_size_mm"]) * 32
    assert f_px == pytest.approx(rendered.attrs["focal_length_px"], rel=1e-12)
    assert float(cfg["extrinsics"]["baseline_mm"]) == pytest.approx(1e3 * rendered.attrs["baseline"])
    lf = read_hci(tmp_path / "lf")
    np.testing.assert_array_equal(lf.disparity[2, 2], rendered.disparity[2, 2])
    assert np.isnan(lf.disparity[0, 0]).all() and np.isnan(lf.disparity[4, 3]).all()


def test_hci_bad_input(tmp_path, rendered):
    with pytest.raises(LightFieldFileError, match="parameters.cfg"):
        read_hci(tmp_path)
    good = write_hci(tmp_path / "lf", rendered.lightfield, rendered.attrs)
    cfg = (good / "parameters.cfg").read_text()
    (good / "parameters.cfg").write_text(cfg.replace("image_resolution_x_px = 32", "image_resolution_x_px = 31"))
    with pytest.raises(LightFieldFileError, match=r"input_Cam000.png: view is 32×32.*parameters.cfg says 32×31"):
        read_hci(good)
    (good / "parameters.cfg").write_text(cfg)
    # A view of the wrong size, named with what was expected.
    write_image(good / "input_Cam007.png", np.zeros((30, 32, 3), np.uint8))
    with pytest.raises(LightFieldFileError, match=r"input_Cam007.png.*30×32.*expected 32×32"):
        read_hci(good)
    # A grey view among colour ones.
    write_image(good / "input_Cam007.png", np.zeros((32, 32, 1), np.uint8))
    with pytest.raises(LightFieldFileError, match=r"input_Cam007.png.*1 channels, expected 32×32 pixels with 3"):
        read_hci(good)
    # An unreadable view file.
    (good / "input_Cam007.png").write_bytes(b"not a png")
    with pytest.raises(LightFieldFileError, match="input_Cam007.png"):
        read_hci(good)
    # A missing view.
    (good / "input_Cam007.png").unlink()
    with pytest.raises(LightFieldFileError, match=r"1 of 25 views missing \(input_Cam007.png"):
        read_hci(good)
    # A parameters.cfg without the camera parameters.
    (good / "parameters.cfg").write_text("[intrinsics]\nfocal_length_mm = 100\n")
    with pytest.raises(LightFieldFileError, match="parameters.cfg.*image_resolution_x_px"):
        read_hci(good)
    (good / "parameters.cfg").write_bytes(b"\xff\xfe\x00binary")
    with pytest.raises(LightFieldFileError, match="parameters.cfg: not a valid HCI"):
        read_hci(good)
    with pytest.raises(ValueError, match="not empty"):
        write_hci(good, rendered.lightfield, rendered.attrs)
    with pytest.raises(ValueError, match="disparity shape"):
        write_hci(tmp_path / "x", rendered.lightfield, rendered.attrs, disparity=np.zeros((3, 3)))
    with pytest.raises(ValueError, match="focus_distance"):
        write_hci(tmp_path / "y", rendered.lightfield, {"baseline": 0.1, "focal_length_px": 10.0,
                                                        "disparity_range": [0, 1]})


def _folder(tmp_path, lf, suffix, write, **sidecar):
    nv, nu = lf.shape[:2]
    for v, u in np.ndindex(nv, nu):
        write(tmp_path / f"view_{v}_{u}{suffix}", lf[v, u])
    spec = {"grid": [nv, nu], "baseline": "12.5 mm", "focal_length_px": 40.0, "focus_distance": 2.0,
            "disparity_range": [-1.0, 1.5], **sidecar}
    (tmp_path / "lightfield.yaml").write_text(yaml.safe_dump(spec))
    return tmp_path


@pytest.mark.parametrize("suffix, bits, tol", [(".png", 8, 0.005), (".png", 16, 2e-5), (".tif", 16, 2e-5),
                                               (".exr", None, 0.0)])
def test_folder_formats_round_trip(tmp_path, rendered, suffix, bits, tol):
    lf0 = rendered.lightfield[:3, :4]
    if bits is None:
        def write(p, img):
            write_image(p, img)
    else:
        def write(p, img):
            write_image(p, linear_to_srgb(img), bits=bits)
    lf = read_folder(_folder(tmp_path, lf0, suffix, write))
    assert np.abs(lf.lightfield - lf0).max() <= tol
    assert lf.attrs["grid"] == [3, 4] and lf.attrs["baseline"] == pytest.approx(0.0125)
    assert lf.attrs["disparity_range"] == [-1.0, 1.5] and lf.attrs["format"] == "folder"


def test_folder_order_units_and_depth_range(tmp_path, rendered):
    lf0 = rendered.lightfield[:2, :3]
    # Files numbered column by column: file k is view (k % 2, k // 2).
    for k in range(6):
        write_image(tmp_path / f"img{k}.exr", lf0[k % 2, k // 2])
    (tmp_path / "lightfield.yaml").write_text(yaml.safe_dump({
        "grid": [2, 3], "order": "column-major", "baseline": 0.02, "focal_length_px": 50,
        "focus_distance": "2 m", "depth_range": ["1 m", 4.0]}))
    lf = read_folder(tmp_path)
    np.testing.assert_array_equal(lf.lightfield, lf0)
    # d = f·b·(1/Z − 1/Z_f) at the far and near ends.
    assert lf.attrs["disparity_range"] == pytest.approx([50 * 0.02 * (0.25 - 0.5), 50 * 0.02 * (1 - 0.5)])


@pytest.mark.parametrize("change, match", [
    ({"grid": [2, 2]}, r"6 view files found.*2×2 = 4"),
    ({"baseline": "3 furlongs"}, "baseline"), ({"baseline": "1.2.3 mm"}, "baseline"),
    ({"colour": "red"}, "unknown keys"),
    ({"order": "zigzag"}, "order"),
    ({"disparity_range": None}, "disparity_range"),
    ({"focus_distance": -1.0}, "focus_distance"),
    ({"focal_length_px": "500 px"}, "focal_length_px"), ({"grid": [0, 3]}, "grid"),
    ({"disparity_range": [2, -1]}, "min <= max"),
    ({"files": ["a.exr", "b.exr", "c.exr", "d.exr", "e.exr", "nothere.exr"]}, "nothere.exr"),
])
def test_folder_bad_sidecar(tmp_path, rendered, change, match):
    spec = {"grid": [2, 3], "baseline": 0.02, "focal_length_px": 50, "focus_distance": 2.0,
            "disparity_range": [-1, 1]}
    spec.update(change)
    spec = {k: v for k, v in spec.items() if v is not None}
    for k, name in enumerate("abcdef"):
        write_image(tmp_path / f"{name}.exr", rendered.lightfield[0, k % 5])
    (tmp_path / "lightfield.yaml").write_text(yaml.safe_dump(spec))
    with pytest.raises(LightFieldFileError, match=match):
        read_folder(tmp_path)


def test_folder_missing_sidecar_and_mixed_files(tmp_path, rendered):
    write_image(tmp_path / "a.exr", rendered.lightfield[0, 0])
    with pytest.raises(LightFieldFileError, match="lightfield.yaml"):
        read_folder(tmp_path)
    (tmp_path / "b.dng").write_bytes(b"x")
    (tmp_path / "lightfield.yaml").write_text(yaml.safe_dump({
        "grid": [1, 2], "baseline": 0.02, "focal_length_px": 50, "focus_distance": 2.0, "disparity_range": [0, 1]}))
    # read_folder looks at images only; format "auto" sees both kinds and refuses.
    with pytest.raises(LightFieldFileError, match=r"1 view files found.*1×2 = 2"):
        read_folder(tmp_path)
    with pytest.raises(LightFieldFileError, match="mixes raw frames and images"):
        layout(tmp_path, "auto")
    with pytest.raises(LightFieldFileError, match="no such light-field folder"):
        read_folder(tmp_path / "nothere")


def _bayer(rgb, shape=(24, 32)):
    """An RGGB mosaic of a constant linear colour (uint16, white 65535)."""
    b = np.empty(shape)
    b[0::2, 0::2], b[0::2, 1::2], b[1::2, 0::2], b[1::2, 1::2] = rgb[0], rgb[1], rgb[1], rgb[2]
    return np.rint(b * 65535).astype(np.uint16)


def test_raw_frames_demosaic_to_their_linear_colours(tmp_path):
    rng = np.random.default_rng(2)
    colours = rng.uniform(0.05, 0.45, (2, 3, 3))
    neutral = np.array([0.5, 1.0, 0.8])
    paths = []
    for v, u in np.ndindex(2, 3):
        paths.append(write_dng(tmp_path / f"v{v}{u}.dng", _bayer(colours[v, u] * neutral), as_shot_neutral=neutral))
    kw = dict(grid=(2, 3), baseline=0.01, focal_length_px=30.0, focus_distance=1.0, disparity_range=(-1, 1))
    # Camera white balance undoes as_shot_neutral: multipliers (2, 1, 1.25).
    lf = read_raw(paths, demosaic="linear", white_balance="camera", color_space="raw", **kw)
    assert lf.lightfield.shape == (2, 3, 24, 32, 3)
    np.testing.assert_allclose(lf.lightfield, np.broadcast_to(colours[:, :, None, None], lf.lightfield.shape),
                               atol=1e-4)
    # No white balance: the raw camera values; explicit multipliers: their product.
    lf = read_raw(paths, demosaic="ahd", white_balance="none", color_space="raw", **kw)
    np.testing.assert_allclose(lf.lightfield[1, 2, 10, 10], colours[1, 2] * neutral, atol=1e-4)
    lf = read_raw(paths, demosaic="linear", white_balance=(2.0, 1.0, 1.25), color_space="srgb", **kw)
    np.testing.assert_allclose(lf.lightfield[0, 1, 12, 12], colours[0, 1], atol=1e-3)
    assert lf.attrs["format"] == "raw" and lf.attrs["disparity_range"] == [-1.0, 1.0]


def test_raw_bad_input(tmp_path):
    good = write_dng(tmp_path / "a.dng", _bayer([0.2, 0.2, 0.2]))
    (tmp_path / "b.dng").write_text("not a raw file")
    kw = dict(grid=(1, 2), baseline=0.01, focal_length_px=30.0, focus_distance=1.0, disparity_range=(-1, 1))
    with pytest.raises(LightFieldFileError, match="b.dng: cannot be read as a camera raw frame"):
        read_raw([good, tmp_path / "b.dng"], **kw)
    with pytest.raises(LightFieldFileError, match="1 files for a 1×2 grid"):
        read_raw([good], **kw)
    with pytest.raises(LightFieldFileError, match="c.dng: no such raw file"):
        read_raw([good, tmp_path / "c.dng"], **kw)
    write_dng(tmp_path / "d.dng", _bayer([0.2, 0.2, 0.2], (24, 36)))
    with pytest.raises(LightFieldFileError, match=r"d.dng: view is 24×36 pixels.*expected 24×32 pixels"):
        read_raw([good, tmp_path / "d.dng"], **kw)
    with pytest.raises(ValueError, match="demosaic"):
        read_raw([good, good], demosaic="magic", **kw)
    with pytest.raises(ValueError, match="white_balance"):
        read_raw([good, good], white_balance=(1.0, 0.0, 1.0), **kw)
