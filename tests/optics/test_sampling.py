"""Resampling (Fig. 3.6), band limits and padding."""

import math

import numpy as np
import pytest

from stages.optics.sampling import (SamplingError, asm_band_limit, crop_or_pad, padded_shape,
                                    resample)
from stages.optics.waves import grid


def gauss(shape, p, w=15e-6, c=(3e-6, -2e-6)):
    y, x = grid(shape, p)
    return np.exp(-((x - c[0]) ** 2 + (y - c[1]) ** 2) / w**2 + 1j * 2e5 * x)


@pytest.mark.parametrize("new_pitch, shape", [(1e-6, None), (0.5e-6, (200, 180)), (2.5e-6, None),
                                              (4e-6, (20, 30)), (2e-6, (40, 100))])
def test_resample_band_limited_field(new_pitch, shape):
    p = 2e-6
    u = gauss((96, 96), p)
    got = resample(u, pitch=p, new_pitch=new_pitch, shape=shape)
    expect_shape = shape or tuple(round(96 * p / new_pitch) for _ in range(2))
    assert got.shape == expect_shape
    truth = gauss(expect_shape, new_pitch)
    assert np.abs(got - truth).max() < 1e-6


def test_crop_pad_round_trip_keeps_origin():
    rng = np.random.default_rng(0)
    u = rng.standard_normal((7, 10))
    big = crop_or_pad(u, (15, 16))
    assert big[15 // 2, 16 // 2] == u[7 // 2, 10 // 2]
    np.testing.assert_array_equal(crop_or_pad(big, (7, 10)), u)


def test_incommensurable_pitch_raises():
    with pytest.raises(SamplingError, match="new_pitch"):
        resample(np.ones((16, 16)), pitch=1.0, new_pitch=math.pi)


def test_asm_band_limit_is_matsushima_at_padding_2():
    n, p, lam, z = 256, 4e-6, 633e-9, 0.3
    padded = padded_shape((n, n), 2)
    du = 1 / (padded[0] * p)
    expected = 1 / (lam * math.sqrt((2 * du * z) ** 2 + 1))
    assert asm_band_limit((n, n), padded, p, lam, z) == pytest.approx((expected, expected))


def test_padded_shape():
    assert padded_shape((100, 64), 2) == (200, 128)
    assert padded_shape((97, 64), 1.5)[0] >= 146
    with pytest.raises(SamplingError, match="padding"):
        padded_shape((64, 64), 0.5)
