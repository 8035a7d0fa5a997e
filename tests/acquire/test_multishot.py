"""Multi-shot flash adjustment (Sect. 7.5): upsampling, camera response, flash tone mapping, the chain."""

import numpy as np
import pytest

from stages.acquire.calibration import Calibration, default_calibration, device_at
from stages.acquire.multishot import (camera_response, color_to_flash, flash_increment, flash_tone_mapping,
                                      joint_bilateral_upsample, multi_shot_mask)

GAMMA = 2.2


def _camera(exposure):
    """8-bit gamma camera: z = round(255 min(1, E)^(1/gamma)); E relative to saturation."""
    return np.rint(255 * np.clip(exposure, 0, 1) ** (1 / GAMMA)).astype(np.uint8)


def _g_true():
    z = np.arange(256.0)
    g = GAMMA * np.log(np.maximum(z, 0.5) / 255)
    return np.repeat(g[:, None], 3, 1)


def test_joint_bilateral_upsampling_snaps_edges_to_colour():
    # a blocky depth edge (true edge at column 37, the coarse one at 40) and a colour edge at 37
    h, w, n = 24, 80, 8
    depth = np.where(np.arange(w) < 40, 1.0, 3.0).astype(np.float32)[None].repeat(h, 0)
    img = np.where(np.arange(w) < 37, 0.2, 0.8).astype(np.float32)[None, :, None].repeat(h, 0).repeat(3, 2)
    out = joint_bilateral_upsample(depth, img, n=n, size=5, sigma_c=0.05)
    row = out[12]
    assert np.all(np.abs(row[:37] - 1.0) < 1e-3) and np.all(np.abs(row[37:] - 3.0) < 1e-3)
    const = joint_bilateral_upsample(np.full((h, w), 2.0, np.float32), img, n=n)
    np.testing.assert_allclose(const, 2.0, rtol=1e-6)


def test_upsampling_fills_holes_and_validates():
    d = np.full((16, 16), 2.0, np.float32)
    d[::3] = np.inf
    out = joint_bilateral_upsample(d, np.zeros((16, 16, 3)), n=2)
    np.testing.assert_allclose(out, 2.0, rtol=1e-6)
    with pytest.raises(ValueError, match="same"):
        joint_bilateral_upsample(d, np.zeros((8, 8, 3)), n=2)
    with pytest.raises(ValueError, match="n ="):
        joint_bilateral_upsample(d, np.zeros((16, 16, 3)), n=0)


def test_camera_response_recovered_from_exposure_series():
    rng = np.random.default_rng(0)
    radiance = rng.uniform(0.002, 1.0, (60, 60, 3)) ** 1.5
    times = [0.25, 0.5, 1.0, 2.0, 4.0, 8.0]
    g = camera_response([_camera(radiance * t) for t in times], times, samples=200)
    assert g.shape == (256, 3) and np.all(g[255] == 0)
    # log-response slope over the mid levels: true d g / d ln z = gamma
    z = np.arange(40, 220)
    slope = np.polyfit(np.log(z), g[z, 1], 1)[0]
    assert slope == pytest.approx(GAMMA, rel=0.05)
    assert np.all(np.diff(g[20:250], axis=0) > 0)


def test_flash_increment_eq_7_18():
    g = _g_true()
    x0 = np.full((2, 2, 3), 0.1)
    df = np.full((2, 2, 3), 0.2)
    inc = flash_increment(_camera(x0), _camera(x0 + df), g)
    np.testing.assert_allclose(inc, 0.2, rtol=0.03)


def test_flash_tone_mapping_never_saturates_and_lifts_dark_pixels():
    rng = np.random.default_rng(1)
    x0 = rng.uniform(0.002, 0.9, (64, 64, 1)).repeat(3, 2)       # no-flash exposure (grey scene)
    df = rng.uniform(0.05, 0.6, (64, 64, 1)).repeat(3, 2)        # full-flash increment
    g = _g_true()
    tone = flash_tone_mapping(_camera(x0), _camera(x0 + df), g)
    assert 0 < tone.k < 1
    e = np.exp(g)
    x0q = e[_camera(x0), 0]
    dfq = np.maximum(e[_camera(x0 + df), 0] - x0q, 0)
    final = x0q + tone.scale[..., None] * dfq
    target = x0q ** tone.k
    assert np.all(final <= target * (1 + 1e-6)) and np.all(final <= 1 + 1e-6)  # never past the curve, saturation
    assert np.all(tone.scale >= 0) and np.all(tone.scale <= 1)
    partial = tone.scale < 1
    np.testing.assert_allclose(final[partial], target[partial], rtol=1e-6)   # on the curve where power allows
    assert tone.scale.max() == pytest.approx(1.0)                             # k is set by a pixel at full power
    gain = final[..., 0] / x0q[..., 0]
    dark, bright = x0q[..., 0] < 0.02, x0q[..., 0] > 0.5
    assert gain[dark].mean() > 1.5 * gain[bright].mean() and gain[bright].max() < 1.2  # measured 1.79 vs 1.05


def test_color_to_flash_identity_geometry():
    dev = device_at((0, 0, 0), 50.0, (20, 30))
    calib = Calibration(color=dev, tof=dev, flash=dev)
    vals = np.random.default_rng(0).uniform(size=(20, 30)).astype(np.float32)
    out = color_to_flash(vals, np.full((20, 30), 2.0, np.float32), calib)
    np.testing.assert_allclose(out, vals, atol=1e-4)
    holes = color_to_flash(vals, np.full((20, 30), np.inf, np.float32), calib)
    np.testing.assert_array_equal(holes, 1.0)


def test_multi_shot_chain_on_a_wall():
    calib = default_calibration()
    depth = np.full(calib.tof.resolution, 3.0, np.float32)
    amp = np.full(calib.tof.resolution, 500.0, np.float32)
    h, w = calib.color.resolution
    no_flash = np.full((h, w, 3), 0.3, np.float32)
    flash = np.full((h, w, 3), 0.6, np.float32)
    res = multi_shot_mask(depth, amp, no_flash, flash, calib, d_off=-2.0, i_sub=80.0, d_sub=1.5,
                          response=_g_true(), out_shape=(192, 256))
    covered = np.isfinite(res.flash_depth)
    assert covered.mean() > 0.8
    np.testing.assert_allclose(res.flash_depth[covered], 3.0, rtol=1e-4)
    np.testing.assert_allclose(res.color_depth[np.isfinite(res.color_depth)], 3.0, rtol=1e-4)
    assert res.mask.shape == (192, 256) and 0 <= res.mask.min() and res.mask.max() <= 1
    assert res.tone is not None and res.tone.scale.shape == (h, w)
    with pytest.raises(ValueError, match="resolution"):
        multi_shot_mask(depth, amp, no_flash[:10], flash[:10], calib, d_off=-2.0, i_sub=80.0)
