"""ToF noise model (Eq. 7.1-7.3): the drawn noise has the analytic standard deviation."""

import numpy as np
import pytest

from stages.acquire.tof_noise import (SPEED_OF_LIGHT, ambiguity_range, depth_sigma, expected_amplitude,
                                      simulate_tof)


def test_sigma_reduces_to_thesis_approximation():
    # BG = 0, c_demod = 0.5: sigma_D = k / sqrt(A_sig), k = c / (2 pi f sqrt 2), A_sig = A / c_demod
    a = np.array([10.0, 40.0, 400.0, 4000.0])
    k = SPEED_OF_LIGHT / (2 * np.pi * 20e6 * np.sqrt(2))
    np.testing.assert_allclose(depth_sigma(a, modulation_frequency=20e6), k / np.sqrt(a / 0.5), rtol=1e-12)


def test_sigma_full_formula_with_background():
    a, bg, cd, f = 200.0, 500.0, 0.4, 30e6
    b = a / cd + bg
    expect = SPEED_OF_LIGHT / (4 * np.pi * f * np.sqrt(2)) * np.sqrt(b) / (cd * (a / cd))
    assert depth_sigma(a, modulation_frequency=f, background=bg, c_demod=cd) == pytest.approx(expect, rel=1e-12)
    assert np.isinf(depth_sigma(0.0))


def test_ambiguity_range_20mhz_is_7_5_m():
    assert ambiguity_range(20e6) == pytest.approx(7.4948, abs=1e-4)


def test_drawn_noise_matches_sigma():
    # 4e4 samples: the sample std is within 2 % (its relative std error is 1/sqrt(2N) = 0.35 %)
    rng = np.random.default_rng(3)
    depth = np.full((200, 200), 2.0)
    for a in (100.0, 1000.0):
        fr = simulate_tof(depth, np.full_like(depth, a), rng=rng)
        assert np.std(fr.depth - 2.0) == pytest.approx(depth_sigma(a), rel=0.02)
        assert abs(np.mean(fr.depth - 2.0)) < 4 * depth_sigma(a) / 200
        # amplitude noise sqrt(B / 2), B = A / c_demod
        assert np.std(fr.amplitude) == pytest.approx(np.sqrt(a / 0.5 / 2), rel=0.03)


def test_outliers_only_below_threshold_and_wrapped():
    rng = np.random.default_rng(5)
    amp = np.where(np.arange(40000).reshape(200, 200) % 2 == 0, 20.0, 5000.0)
    depth = np.full(amp.shape, 3.0)
    fr = simulate_tof(depth, amp, rng=rng, outlier_probability=0.3)
    low = amp < 40
    far_off_low = np.abs(fr.depth[low] - 3.0) > 8 * depth_sigma(20.0)
    far_off_high = np.abs(fr.depth[~low] - 3.0) > 8 * depth_sigma(5000.0)
    # uniform outliers land within 8 sigma of the truth with probability 16 sigma / 7.5 m ~ 0.58 at A = 20
    assert 0.3 * 0.3 < far_off_low.mean() < 0.3 * 0.6
    assert far_off_high.mean() == 0.0
    assert fr.depth.min() >= 0 and fr.depth.max() < ambiguity_range(20e6)


def test_no_surface_is_noise_and_frames_reproduce():
    depth = np.full((8, 8), np.inf)
    a = simulate_tof(depth, np.zeros((8, 8)), rng=np.random.default_rng(1))
    b = simulate_tof(depth, np.zeros((8, 8)), rng=np.random.default_rng(1))
    np.testing.assert_array_equal(a.depth, b.depth)
    assert np.all(a.amplitude == 0) and np.all(np.isfinite(a.depth))


def test_expected_amplitude_inverse_square():
    a = expected_amplitude(np.array([1.0, 2.0, np.inf]), albedo=0.5, cos_incidence=0.8, amplitude_at_1m=1000)
    np.testing.assert_allclose(a, [400.0, 100.0, 0.0], rtol=1e-6)


@pytest.mark.parametrize("kw, word", [({"outlier_probability": 2.0}, "outlier_probability"),
                                      ({"modulation_frequency": -1.0}, "modulation_frequency"),
                                      ({"c_demod": 0.0}, "c_demod")])
def test_bad_parameters_named(kw, word):
    with pytest.raises(ValueError, match=word):
        simulate_tof(np.ones((4, 4)), np.ones((4, 4)), rng=np.random.default_rng(0), **kw)


def test_rng_must_be_generator():
    with pytest.raises(ValueError, match="rng"):
        simulate_tof(np.ones((4, 4)), np.ones((4, 4)), rng=0)
