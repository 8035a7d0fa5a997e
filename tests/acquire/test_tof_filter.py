"""ToF filters (Sect. 7.4.1): analytic cases, then a simulated frame of a rendered scene."""

import numpy as np
import pytest

from stages.acquire.calibration import default_calibration
from stages.acquire.tof_filter import (bilateral_filter, filter_tof, median_low_amplitude, rise_distance,
                                       sigma_a, sigma_d, trilateral_filter)
from stages.acquire.tof_noise import expected_amplitude, simulate_tof


def test_constant_frame_unchanged():
    d = np.full((20, 30), 2.5, np.float32)
    a = np.full_like(d, 300.0)
    np.testing.assert_allclose(trilateral_filter(d, a), 2.5, rtol=1e-6)
    np.testing.assert_allclose(bilateral_filter(d), 2.5, rtol=1e-6)


def test_linear_ramp_preserved_in_interior():
    # symmetric weights about the centre reproduce a linear function exactly (away from the border)
    d = (1.0 + 0.01 * np.arange(40)[None, :] + 0.02 * np.arange(30)[:, None]).astype(np.float32)
    a = np.full_like(d, 500.0)
    out = trilateral_filter(d, a, iterations=1)
    np.testing.assert_allclose(out[2:-2, 2:-2], d[2:-2, 2:-2], atol=2e-6)


def test_noise_reduction_equals_spatial_kernel_with_wide_ranges():
    # with range kernels far wider than the noise, one pass is a Gaussian filter: var ratio sum w^2 / (sum w)^2
    rng = np.random.default_rng(0)
    d = (3.0 + 0.01 * rng.standard_normal((300, 300))).astype(np.float32)
    a = np.full_like(d, 1e5)
    out = trilateral_filter(d, a, sigma_p=1.5, sigma_d_init=10.0, sigma_a_init=1e9, sigma_a_min=1e9,
                            tau_a=1.0, iterations=1)
    y, x = np.mgrid[-2:3, -2:3]
    w = np.exp(-(x**2 + y**2) / (2 * 1.5**2))
    expect = np.sqrt((w**2).sum() / w.sum() ** 2)
    assert np.std(out[3:-3, 3:-3] - 3.0) / 0.01 == pytest.approx(expect, rel=0.03)


def test_step_kept_when_range_kernel_narrow():
    d = np.where(np.arange(30)[None, :] < 15, 1.0, 2.0).astype(np.float32).repeat(20, 0)
    out = trilateral_filter(d, np.full_like(d, 1000.0))
    np.testing.assert_allclose(out, d, atol=1e-6)


def test_adaptive_widths_eq_7_6_7_7():
    np.testing.assert_allclose(sigma_d(np.array([100.0]), sigma_d_init=0.02, tau_a=400.0), 0.02 * 5, rtol=1e-6)
    s = sigma_a(np.array([0.0, 50.0, 100.0]), sigma_a_init=300.0, sigma_a_min=40.0, tau_a=50.0)
    np.testing.assert_allclose(s, [40.0, 170.0, 300.0], rtol=1e-5)


def test_median_replaces_only_low_amplitude_pixels():
    d = np.full((9, 9), 2.0, np.float32)
    d[4, 4] = 7.0  # outlier
    d[1, 1] = 5.0  # a genuine bright detail
    a = np.full_like(d, 500.0)
    a[4, 4] = 10.0
    out = median_low_amplitude(d, a)
    assert out[4, 4] == 2.0 and out[1, 1] == 5.0
    np.testing.assert_array_equal(np.delete(out.ravel(), 40), np.delete(d.ravel(), 40))


def test_rise_distance():
    assert rise_distance([0, 0, 0, 0, 1, 1, 1, 1]) == pytest.approx(0.8)
    assert rise_distance(np.r_[np.zeros(10), np.linspace(0, 1, 11), np.ones(10)]) == pytest.approx(8.0)
    with pytest.raises(ValueError, match="no step"):
        rise_distance(np.ones(8))


def test_bad_input_named():
    with pytest.raises(ValueError, match="size"):
        trilateral_filter(np.ones((8, 8)), np.ones((8, 8)), size=4)
    with pytest.raises(ValueError, match="same shape"):
        trilateral_filter(np.ones((8, 8)), np.ones((8, 9)))
    with pytest.raises(ValueError, match="non-finite"):
        bilateral_filter(np.full((8, 8), np.nan))


def _two_planes_frames(seeds):
    """ToF views of a near plane (left, 1.5 m) before a far one (2.0 m), rendered by stages.scene."""
    from stages.scene import scenes
    from stages.scene.camera import PinholeCamera
    from stages.scene.render import render

    c = default_calibration().camera("tof")
    cam = PinholeCamera(position=c["position"], look_at=c["look_at"], up=c["up"],
                        focal_length_px=c["focal_length_px"], resolution=c["resolution"])
    r = render(scenes.get("two_planes", far=2.0), cam)
    dist = np.linalg.norm(r.position - np.asarray(cam.position), axis=-1)
    amp = expected_amplitude(dist, albedo=r.albedo.mean(-1), cos_incidence=r.depth / dist, amplitude_at_1m=2000)
    return r.depth, [simulate_tof(r.depth, amp, rng=np.random.default_rng(s)) for s in seeds]


def test_jatf_on_simulated_frames_halves_error_beats_bilateral_keeps_edge():
    # bench_tof_filter.py measures (5 seeds): JATF/none 0.22, JATF/best bilateral 0.68, edge 0.95 px.
    # Here 3 other seeds, pooled: <= 0.5 of no filtering, below each bilateral width, edge < 1.5 px.
    # (Per frame the bilateral can win: its RMS hangs on the few outliers the median misses,
    # which the JATF removes; on well-lit pixels alone a well-chosen bilateral is ~15 % better.)
    depth, frames = _two_planes_frames((21, 22, 23))
    meds = [median_low_amplitude(f.depth, f.amplitude) for f in frames]
    jatf = [filter_tof(f.depth, f.amplitude) for f in frames]

    def rms(xs):
        return np.sqrt(np.mean([np.mean((x - depth) ** 2) for x in xs]))
    assert rms(jatf) <= 0.5 * rms([f.depth for f in frames])
    for s in (0.1, 0.2, 0.3, 0.5):
        assert rms(jatf) < rms([bilateral_filter(m, sigma_d=s) for m in meds])
    edge = int(np.argmax(depth[72] > 1.75))
    cols = slice(edge - 8, edge + 8)
    assert rise_distance(depth[20:-20, cols].mean(0)) == pytest.approx(0.8, abs=0.05)
    assert rise_distance(np.mean([j[20:-20, cols].mean(0) for j in jatf], 0)) < 1.5
