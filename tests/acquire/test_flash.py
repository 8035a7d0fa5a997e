"""Flash adjustment (Sect. 7.4.2-7.4.3): f_c, f_att and d_cmax analytically, edge diffusion, the whole chain."""

import warnings

import numpy as np
import pytest

from stages.acquire.calibration import default_calibration
from stages.acquire.flash import (CompensationRangeWarning, attenuation, check_compensation_range, color_filter,
                                  compensation_mask, depth_compensation, image_filter, max_compensation_depth,
                                  shallow_edge_diffusion, single_shot_mask)
from stages.acquire.reproject import pixel_rays, scaled_intrinsics

KW = {"d_off": -2.0, "d_sub": 1.5, "i_sub": 80.0}


def test_compensated_irradiance_is_that_of_the_virtual_source():
    # the flash falls off as 1/d^2: f_c(d)/d^2 must be proportional to 1/(d - d_off)^2
    d = np.linspace(0.5, 8.0, 50)
    irr = depth_compensation(d, **KW) / d**2
    np.testing.assert_allclose(irr * (d - KW["d_off"]) ** 2, irr[0] * (d[0] - KW["d_off"]) ** 2, rtol=1e-5)
    # at the subject the flash projects exactly I_sub
    assert depth_compensation(1.5, **KW) == pytest.approx(80.0, rel=1e-6)
    # no offset: a plain flash at I_sub everywhere
    np.testing.assert_allclose(depth_compensation(d, d_off=0.0, d_sub=1.5, i_sub=80.0), 80.0, rtol=1e-6)
    # far limit
    assert depth_compensation(np.inf, **KW) == pytest.approx(80 * 3.5**2 / 1.5**2, rel=1e-6)


def test_attenuation_eq_7_10():
    np.testing.assert_allclose(attenuation(np.array([0.0, 100.0, 255.0, 400.0])), [255.0, 155.0, 0.0, 0.0])


def test_d_cmax_is_where_f_c_reaches_full_power():
    d_cmax = max_compensation_depth(**KW, i_max=255.0)
    assert np.isfinite(d_cmax) and d_cmax > KW["d_sub"]
    assert depth_compensation(d_cmax, **KW) == pytest.approx(255.0, rel=1e-5)
    assert depth_compensation(0.99 * d_cmax, **KW) < 255.0 < depth_compensation(1.01 * d_cmax, **KW)
    # closed form: sqrt(I_max) d_sub |d_off| / (sqrt(I_sub)(d_sub - d_off) - sqrt(I_max) d_sub)
    expect = np.sqrt(255) * 1.5 * 2.0 / (np.sqrt(80) * 3.5 - np.sqrt(255) * 1.5)
    assert d_cmax == pytest.approx(expect, rel=1e-12)
    # the asymptote I_sub (d_sub - d_off)^2 / d_sub^2 below I_max: compensation reaches everywhere
    assert max_compensation_depth(d_off=-0.5, d_sub=1.5, i_sub=80.0) == np.inf


def test_warning_beyond_d_cmax_names_the_numbers():
    d_cmax = max_compensation_depth(**KW)
    with pytest.warns(CompensationRangeWarning, match=r"d_cmax = 6\.52 m.*farthest 9\.00 m.*lower I_sub to \d+"):
        check_compensation_range(np.array([1.0, 2.0, 9.0]), **KW)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert check_compensation_range(np.array([1.0, 0.9 * d_cmax, np.inf]), **KW) == d_cmax


def test_recommended_i_sub_reaches_the_far_end():
    with pytest.warns(CompensationRangeWarning) as rec:
        check_compensation_range(np.array([9.0]), **KW)
    i_ok = float(str(rec[0].message).split("lower I_sub to ")[1].split()[0])
    assert max_compensation_depth(d_off=-2.0, d_sub=1.5, i_sub=i_ok - 0.5) >= 9.0


@pytest.mark.parametrize("kw, word", [({"d_off": 1.0}, "d_off"), ({"d_sub": 0.0}, "d_sub"),
                                      ({"i_sub": -1.0}, "i_sub")])
def test_bad_user_parameters(kw, word):
    with pytest.raises(ValueError, match=word):
        depth_compensation(1.0, **(KW | kw))


def _step(near=1.0, far=3.0, edge=30, shape=(40, 64)):
    d = np.full(shape, far, np.float32)
    d[:, :edge] = near
    return d


def test_edge_diffusion_moves_edge_towards_far_side_conservatively():
    d = _step()
    out = shallow_edge_diffusion(d, width=2.0, max_shift=4)
    assert np.all(out <= d + 1e-6)                       # conservative: never deeper
    np.testing.assert_array_equal(out[:, :28], d[:, :28])  # near side untouched
    np.testing.assert_array_equal(out[:, 36:], d[:, 36:])  # far from the edge untouched
    # a 2 m step moves by min(2 px/m * 2 m, 4) = 4 px: columns 30..33 now near
    row = out[20]
    assert np.all(row[30:33] < 1.05) and row[35] == pytest.approx(3.0)
    # no shift asked: nothing changes
    np.testing.assert_array_equal(shallow_edge_diffusion(d, max_shift=0), d)


def test_edge_diffusion_shift_grows_with_step():
    small = shallow_edge_diffusion(_step(1.0, 1.5), width=4.0, max_shift=6)
    big = shallow_edge_diffusion(_step(1.0, 3.0), width=4.0, max_shift=6)
    assert (small[20] < 1.25).sum() < (big[20] < 2.0).sum()


def test_compensation_mask_matches_eq_7_9_on_a_wall():
    calib = default_calibration()
    K, shape = scaled_intrinsics(calib["flash"], (96, 128))
    z = np.full(shape, 2.5, np.float32)
    z[:4] = np.inf
    mask, dist = compensation_mask(z, K, **KW, i_max=255.0)
    xy = pixel_rays(K, None, shape)
    r = 2.5 * np.sqrt(1 + (xy**2).sum(-1))
    np.testing.assert_allclose(mask[4:], np.minimum(depth_compensation(r, **KW), 255)[4:] / 255, rtol=1e-5)
    np.testing.assert_allclose(mask[:4], 80 / 255, rtol=1e-6)


def test_single_shot_chain_on_noise_free_wall():
    # an exact ToF frame of a wall at 3 m: the chain must give the analytic mask everywhere it covers
    calib = default_calibration()
    tof = calib["tof"]
    depth = np.full(tof.resolution, 3.0, np.float32)
    amp = np.full(tof.resolution, 500.0, np.float32)
    res = single_shot_mask(depth, amp, calib, d_off=-2.0, i_sub=80.0, d_sub=1.5, out_shape=(192, 256))
    assert res.mask.shape == (192, 256) and res.mask.dtype == np.float32
    K, shape = scaled_intrinsics(calib["flash"], (192, 256))
    covered = np.isfinite(res.flash_depth)
    assert covered.mean() > 0.9
    np.testing.assert_allclose(res.flash_depth[covered], 3.0, rtol=1e-5)
    xy = pixel_rays(K, None, shape)
    r = 3.0 * np.sqrt(1 + (xy**2).sum(-1))
    expect = np.minimum(depth_compensation(r, d_off=-2.0, d_sub=1.5, i_sub=80.0), 255) / 255
    np.testing.assert_allclose(res.mask[covered], expect[covered], rtol=1e-4)
    assert set(res.timings) >= {"filter", "reproject", "edge_diffusion", "mask", "total"}
    assert res.d_cmax == pytest.approx(max_compensation_depth(d_off=-2.0, d_sub=1.5, i_sub=80.0))


def test_single_shot_warns_when_scene_beyond_d_cmax():
    calib = default_calibration()
    depth = np.full(calib["tof"].resolution, 9.0, np.float32)
    amp = np.full(calib["tof"].resolution, 500.0, np.float32)
    with pytest.warns(CompensationRangeWarning, match="beyond d_cmax"):
        res = single_shot_mask(depth, amp, calib, d_off=-2.0, i_sub=80.0, d_sub=1.5, out_shape=(96, 128))
    assert res.mask.max() == pytest.approx(1.0)


def test_artistic_filters():
    m = np.full((4, 6), 0.5, np.float32)
    np.testing.assert_allclose(color_filter(m, (1.0, 0.8, 0.5))[1, 1], [0.5, 0.4, 0.25])
    img = np.zeros((8, 12, 3), np.float32)
    img[..., 2] = 1.0
    out = image_filter(m, img)
    assert out.shape == (4, 6, 3)
    np.testing.assert_allclose(out[..., 2], 0.5)
    np.testing.assert_allclose(out[..., :2], 0.0)
    with pytest.raises(ValueError, match="color"):
        color_filter(m, (2.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="image"):
        image_filter(m, np.full((4, 4, 3), 2.0))


def test_single_shot_flash_depth_is_conservative_on_a_rendered_scene():
    # exact ToF depth of two planes (1.5 m left, 3 m right): the flash-view depth must match the depth
    # rendered directly from the flash away from the edge, and never be deeper than it (Sect. 7.4.2)
    from stages.scene import scenes
    from stages.scene.camera import PinholeCamera
    from stages.scene.render import render

    calib = default_calibration()
    scene = scenes.get("two_planes")

    def cam(name, scale=1):
        c = calib.camera(name)
        h, w = c["resolution"]
        return PinholeCamera(position=c["position"], look_at=c["look_at"], up=c["up"],
                             focal_length_px=c["focal_length_px"] / scale, resolution=(h // scale, w // scale))
    tof = render(scene, cam("tof"))
    res = single_shot_mask(tof.depth, np.full(tof.depth.shape, 500.0, np.float32), calib, d_off=-2.0, i_sub=80.0,
                           d_sub=1.5, out_shape=(192, 256))
    truth = render(scene, cam("flash", 4)).depth
    both = np.isfinite(truth) & np.isfinite(res.flash_depth)
    assert both.mean() > 0.9
    rel = res.flash_depth[both] / truth[both] - 1
    assert np.mean(np.abs(rel) < 1e-3) > 0.97         # exact away from the edge (measured 99.2 %)
    assert np.mean(rel > 0.01) < 0.002                 # deeper than the truth: measured never
