"""Compositing (Fig. 4.15e): occlusion order right on every pixel away from edges."""

import numpy as np
import pytest

from stages import composite, phase_depth
from stages.composite import HOLOGRAM, NONE, RASTER
from stages.contract import NodeView, run_plan
from stages.imageio import write_image
from stages.inverse_ops.phase import epsilon_for_range
from tests.inverse._holograms import point_sources

L1, F, PITCH, F_PX, RES = 0.5e-6, 20e-3, 2e-6, 320.0, (24, 24)
L2 = epsilon_for_range(L1, 2e-3) * L1
Z_HOLO, Z_FRONT, Z_BACK = 20.5e-3, 19.0e-3, 21.5e-3


@pytest.fixture(scope="module")
def view():
    """Hologram view of a textured plane at Z_HOLO covering pixels 6..17, 4 random-phase iterations.

    One iteration leaves dark speckles inside the plane that the opacity threshold masks;
    the max-|U| over iterations (Sect. 4.4.3) fills them.
    """
    t, s = np.mgrid[6:18, 6:18]
    tx, ty = (s - 11.5) / F_PX, -(t - 11.5) / F_PX
    pts = np.stack([Z_HOLO * tx, Z_HOLO * ty, np.full_like(tx, -Z_HOLO)], -1).reshape(-1, 3)
    rng = np.random.default_rng(0)
    amp = np.sqrt(0.5 + 0.5 * rng.random(len(pts)))
    field = []
    for _ in range(4):
        ph = rng.random(len(pts)) * 2 * np.pi
        field.append([point_sources((128, 128), pitch=PITCH, wavelength=lam, points=pts, amplitudes=amp, phases=ph,
                                    unit=True) for lam in (L1, L2)])
    field = np.array(field)
    node = NodeView.from_numpy({"field": field}, dict(pitch=PITCH, wavelengths=[L1, L2], shape=[128, 128],
                                                      amplitude="unit"))
    return run_plan(phase_depth.STAGE, {"hologram": node},
                    phase_depth.Params(focus_distance=F, focal_length_px=F_PX, resolution=RES))


def _raster():
    """Left half a red surface in front of the hologram's plane, right half a green one behind it."""
    rgb = np.zeros(RES + (3,), np.float32)
    depth = np.empty(RES, np.float32)
    rgb[:, :12, 0], depth[:, :12] = 0.8, Z_FRONT
    rgb[:, 12:, 1], depth[:, 12:] = 0.6, Z_BACK
    return rgb, depth


def _expected():
    exp = np.full(RES, RASTER, np.uint8)
    exp[6:18, 12:18] = HOLOGRAM
    away = np.ones(RES, bool)
    away[4:20, 4:20] &= False                  # the hologram plane's border +-2 px ...
    away[8:16, 8:16] = True                    # ... but its interior is fine
    away[:, 10:14] = False                     # the raster's depth step
    return exp, away


def _check(out):
    exp, away = _expected()
    src = out.arrays["source"][...]
    np.testing.assert_array_equal(src[away], exp[away])
    img = out.arrays["image"][...]
    left = away & (exp == RASTER) & (np.arange(24)[None, :] < 12)
    assert np.allclose(img[left], [0.8, 0, 0], atol=1e-4)       # 16-bit PNG: 1/65535
    holo_depth = out.arrays["depth"][...][away & (exp == HOLOGRAM)]
    assert np.all(np.abs(holo_depth - Z_HOLO) < 0.04e-3)        # 1 % of the 4 mm range


def test_depth_test_with_an_rgbd_node(view):
    rgb, depth = _raster()
    rgbd = NodeView.from_numpy({"image": rgb, "depth": depth})
    _check(run_plan(composite.STAGE, {"view": view, "rgbd": rgbd}, composite.Params()))


def test_png_and_pfm_files(view, tmp_path):
    rgb, depth = _raster()
    write_image(tmp_path / "r.png", rgb, bits=16)
    write_image(tmp_path / "d.pfm", depth)
    params = composite.Params(image=str(tmp_path / "r.png"), depth=str(tmp_path / "d.pfm"))
    assert composite.sources(params) == [str(tmp_path / "r.png"), str(tmp_path / "d.pfm")]
    _check(run_plan(composite.STAGE, {"view": view}, params))


def test_png_depth_with_scale_and_exr_with_depth_channel(view, tmp_path):
    rgb, depth = _raster()
    write_image(tmp_path / "r.png", rgb, bits=16)
    write_image(tmp_path / "d.png", depth / 0.05, bits=16)           # 16-bit, 5 cm at full scale
    _check(run_plan(composite.STAGE, {"view": view},
                    composite.Params(image=str(tmp_path / "r.png"), depth=str(tmp_path / "d.png"), depth_scale=0.05)))
    write_image(tmp_path / "rgbz.exr", np.concatenate([rgb, depth[..., None]], -1))
    _check(run_plan(composite.STAGE, {"view": view}, composite.Params(image=str(tmp_path / "rgbz.exr"))))


def test_empty_everywhere_is_marked_and_black():
    img, d, src = composite.depth_test(np.ones((2, 2, 3)), np.full((2, 2), np.inf),
                                       np.ones((2, 2, 3)), np.array([[1.0, np.inf], [np.inf, np.inf]]))
    assert src[0, 0] == RASTER and np.all(src.ravel()[1:] == NONE) and img[1, 1].sum() == 0


def test_size_mismatch_and_missing_depth_are_explained(view, tmp_path):
    write_image(tmp_path / "small.png", np.zeros((8, 8, 3), np.float32))
    write_image(tmp_path / "small.pfm", np.ones((8, 8), np.float32))
    with pytest.raises(ValueError, match="must match"):
        run_plan(composite.STAGE, {"view": view}, composite.Params(image=str(tmp_path / "small.png"),
                                                                   depth=str(tmp_path / "small.pfm")))
    with pytest.raises(ValueError, match="carries no depth"):
        composite.read_rgbd(composite.Params(image=str(tmp_path / "small.png")))
