"""Criteria of one shear plane against analytic values (Eq. 6.1-6.2)."""

import numpy as np
import pytest
from scipy import fft as sfft

from stages.depth.criteria import (apodization_window, dct_eigenvalues, fmc_weight,
                                   frequency_minimization_criterion, plane_criterion, variance_criterion)

SHAPE = (5, 5)


def _mode(kv, ku, amplitude=1.0, shape=SHAPE):
    """A plane holding one orthonormal DCT-II mode of the given amplitude."""
    spec = np.zeros(shape)
    spec[kv, ku] = amplitude
    return sfft.idctn(spec, norm="ortho")


def _fast(plane, gain, apod="none"):
    nv, nu = plane.shape
    fv, fu = apodization_window(nv, apod), apodization_window(nu, apod)
    lam1 = dct_eigenvalues(max(nv, nu))[1]
    return plane_criterion(plane.ravel().astype(np.float64), nv, nu, fv, fu, gain, 1.0 / lam1, True)[0]


def test_constant_plane_has_zero_fmc_and_variance():
    plane = np.full(SHAPE, 0.3)
    w = fmc_weight(SHAPE, gain=1.0)
    assert frequency_minimization_criterion(plane, w) == pytest.approx(0.0, abs=1e-15)
    assert variance_criterion(plane) == pytest.approx(0.0, abs=1e-15)
    assert _fast(plane, 1.0) == pytest.approx(0.0, abs=1e-15)


@pytest.mark.parametrize("kv,ku", [(0, 1), (1, 0), (2, 3), (4, 4)])
@pytest.mark.parametrize("gain", [0.0, 0.5, 2.0])
def test_single_mode_gives_its_weight(kv, ku, gain):
    # One DCT mode of amplitude A: FMC = w(P) A^2 / n with w = 1 + gain (lambda/lambda_1 - 1).
    a = 0.7
    plane = 0.5 + _mode(kv, ku, a)
    lam = dct_eigenvalues(5)[kv] + dct_eigenvalues(5)[ku]
    expected = (1 + gain * (lam / dct_eigenvalues(5)[1] - 1)) * a * a / 25
    w = fmc_weight(SHAPE, gain=gain)
    assert frequency_minimization_criterion(plane, w) == pytest.approx(expected, rel=1e-12)
    assert _fast(plane, gain) == pytest.approx(expected, rel=1e-9)


def test_zero_gain_is_the_variance():
    rng = np.random.default_rng(3)
    planes = rng.random((10, *SHAPE))
    w = fmc_weight(SHAPE, gain=0.0)
    np.testing.assert_allclose(frequency_minimization_criterion(planes, w), variance_criterion(planes), rtol=1e-12)


@pytest.mark.parametrize("apod", ["none", "hann"])
def test_fast_kernel_matches_transform(apod):
    rng = np.random.default_rng(4)
    for shape in [(5, 5), (3, 7)]:
        w = fmc_weight(shape, gain=1.3)
        for _ in range(5):
            plane = rng.random(shape)
            ref = frequency_minimization_criterion(plane, w, apodization=apod)
            assert _fast(plane, 1.3, apod) == pytest.approx(ref, rel=1e-9)


def test_highpass_weight_ignores_lowest_ring():
    w = fmc_weight(SHAPE, gain=0.0, kind="highpass")
    plane = 0.5 + _mode(0, 1) + _mode(1, 1)
    assert frequency_minimization_criterion(plane, w) == pytest.approx(0.0, abs=1e-15)
    assert frequency_minimization_criterion(0.5 + _mode(0, 2), w) == pytest.approx(1 / 25)


def test_bad_weight_parameters():
    with pytest.raises(ValueError, match="gain"):
        fmc_weight(SHAPE, gain=-1)
    with pytest.raises(ValueError, match="kind"):
        fmc_weight(SHAPE, gain=1, kind="ring")
    with pytest.raises(ValueError, match="apodization"):
        apodization_window(5, "gauss")


def test_a_small_shear_error_lives_in_the_lowest_frequency():
    # The plane of a point sheared by a small error delta is the ramp delta*(u - uc)*dI/ds: on 9 views
    # 98.8 % of its DCT-II energy is at frequency (0, 1), so the literal high-pass weight (lowest ring
    # dropped) sees 1.2 % of it, and the white-noise variance of the fitted shear error,
    # sum(w^2 S^2) / sum(w S^2)^2, is smallest for the flat weight (the variance) - criteria Notes.
    from scipy import fft
    from stages.depth.criteria import fmc_weight
    ramp = np.tile(np.arange(9) - 4.0, (9, 1))
    energy = fft.dctn(ramp, norm="ortho") ** 2
    assert energy[0, 1] / energy.sum() == pytest.approx(0.98764, abs=1e-4)

    def spread(w):
        return (w**2 * energy).sum() / (w * energy).sum() ** 2 * energy.sum()

    flat = fmc_weight((9, 9), gain=0.0)
    ratios = [spread(fmc_weight((9, 9), gain=g)) / spread(flat) for g in (0.1, 0.5, 1.0, 4.0)]
    assert np.all(np.diff(ratios) > 0) and ratios[0] > 1.0
    assert ratios[2] == pytest.approx(1.875, abs=1e-3)
    assert spread(fmc_weight((9, 9), gain=0, kind="highpass")) / spread(flat) == pytest.approx(80.9, abs=0.1)
