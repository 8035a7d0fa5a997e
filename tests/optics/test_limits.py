"""Appendix A limits against the thesis' own formulas and an independent pupil computation."""

import math

import numpy as np
import pytest
from scipy.special import j1

from stages.optics.limits import (angular_sampling, circle_of_confusion, defocus_otf,
                                  depth_of_field, max_field_of_view, max_resolved_frequency,
                                  speckle_size)

F, NUM, LAM = 0.05, 4.0, 0.5e-6


def test_coc_reproduces_eq_a1():
    zn, zf = 1.8, 2.5
    focus = 2 * zn * zf / (zn + zf)
    a1 = F**2 * (zf - zn) / (NUM * (2 * zn * zf - F * (zn + zf)))  # Eq. A.1
    for z in (zn, zf):
        c = circle_of_confusion(z, focal_length=F, f_number=NUM, focus_distance=focus)
        assert c.defocus == pytest.approx(a1, rel=1e-12)
    assert circle_of_confusion(focus, focal_length=F, f_number=NUM, focus_distance=focus).defocus == 0


def test_coc_diffraction_term():
    c = circle_of_confusion(2.0, focal_length=F, f_number=NUM, focus_distance=2.0, wavelength=LAM)
    assert c.diffraction == pytest.approx(2.44 * LAM * NUM * (1 + F / (2.0 - F)))
    assert c.total == pytest.approx(c.diffraction)


def test_depth_of_field_is_eq_a2_and_consistent_with_coc():
    z, c = 2.0, 30e-6
    dof = depth_of_field(focal_length=F, f_number=NUM, coc=c, focus_distance=z)
    a2 = 2 * z * NUM * c * F**2 * (z - F) / (F**4 - (NUM * c * (z - F)) ** 2)  # Eq. A.2
    assert dof.extent == pytest.approx(a2, rel=1e-12)
    for limit in (dof.near, dof.far):
        got = circle_of_confusion(limit, focal_length=F, f_number=NUM, focus_distance=z).defocus
        assert got == pytest.approx(c, rel=1e-9)


def pupil_otf(s, coc):
    """OTF by autocorrelating the defocused pupil exp(i k W20 ρ²), c = 8 N W20 (independent)."""
    m, r = 512, 100
    y, x = np.mgrid[-m // 2:m // 2, -m // 2:m // 2]
    rho2 = (x * x + y * y) / r**2
    kw = math.pi * coc / (4 * NUM * LAM)
    pupil = (rho2 <= 1) * np.exp(1j * kw * rho2)
    ac = np.fft.ifft2(np.abs(np.fft.fft2(pupil)) ** 2)
    shift = int(round(2 * s * r))
    return ac[0, shift].real / ac[0, 0].real, shift / (2 * r)


@pytest.mark.parametrize("coc", [0.0, 5e-6, 20e-6])
def test_defocus_otf_matches_pupil_autocorrelation(coc):
    cutoff = 1 / (LAM * NUM)
    for s in (0.1, 0.3, 0.5, 0.8):
        truth, s_eff = pupil_otf(s, coc)
        got = defocus_otf(s_eff * cutoff, wavelength=LAM, f_number=NUM, coc=coc)
        assert abs(got - truth) < 2e-3
    assert defocus_otf(1.01 * cutoff, wavelength=LAM, f_number=NUM, coc=coc) == 0


def test_defocus_otf_geometric_limit():
    coc, nu = 2e-3, 500.0  # large blur, low frequency (s = 1e-3): diffraction negligible
    g = math.pi * nu * coc
    got = defocus_otf(nu, wavelength=LAM, f_number=NUM, coc=coc)
    assert got == pytest.approx(2 * j1(g) / g, abs=2e-3)


def test_rayleigh_frequency_in_focus():
    nu = max_resolved_frequency(wavelength=LAM, f_number=NUM, coc=0.0)
    s = nu * LAM * NUM
    assert (2 / math.pi) * (math.acos(s) - s * math.sqrt(1 - s * s)) == pytest.approx(0.19, abs=1e-8)
    defocused = max_resolved_frequency(wavelength=LAM, f_number=NUM, coc=20e-6)
    assert defocused < nu
    assert defocus_otf(defocused, wavelength=LAM, f_number=NUM, coc=20e-6) == pytest.approx(0.19, abs=1e-6)


def test_sampling_fov_speckle():
    assert angular_sampling(wavelength=LAM, aperture=1e-3) == pytest.approx(math.asin(5e-4))
    assert max_field_of_view(wavelength=LAM, pitch=8e-6) == pytest.approx(2 * math.asin(LAM / 16e-6))
    assert max_field_of_view(wavelength=LAM, pitch=0.2e-6) == pytest.approx(math.pi)
    assert speckle_size(wavelength=LAM, distance=0.5, aperture=2e-3) == pytest.approx(1.25e-4)
    with pytest.raises(ValueError, match="aperture"):
        speckle_size(wavelength=LAM, distance=0.5, aperture=0)
    with pytest.raises(ValueError, match="focus_distance"):
        circle_of_confusion(1.0, focal_length=F, f_number=NUM, focus_distance=0.01)
