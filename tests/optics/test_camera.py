"""The wave camera (Sect. 4.4.1): pixel mapping of Eq. 4.6, focus, Rayleigh resolution."""

import numpy as np
import pytest

from stages.optics.camera import (aperture_mask, apodization, directions_to_pixels,
                                  focal_length_px, pixels_to_directions, render_aperture, thin_lens)
from stages.optics.waves import grid, plane_wave, spherical_wave

N, P, LAM = 256, 4e-6, 0.5e-6


def centroid(img, frac=0.3):
    t, s = np.meshgrid(np.arange(img.shape[0]), np.arange(img.shape[1]), indexing="ij")
    w = img * (img > frac * img.max())
    return (t * w).sum() / w.sum(), (s * w).sum() / w.sum()


def test_directions_to_pixels_round_trip_and_sign():
    res, fov = (48, 64), np.deg2rad(30)
    t, s = np.meshgrid(np.arange(48.0), np.arange(64.0), indexing="ij")
    a, b = pixels_to_directions(t, s, fov=fov, resolution=res)
    t2, s2 = directions_to_pixels(a, b, fov=fov, resolution=res)
    np.testing.assert_allclose(t2, t, atol=1e-9)
    np.testing.assert_allclose(s2, s, atol=1e-9)
    # light from a point at +x, +y in the scene arrives with alpha, beta < 0 and lands right/up
    tt, ss = directions_to_pixels(-0.1, -0.05, fov=fov, resolution=res)
    assert ss > 31.5 and tt < 23.5
    # the top edge of the image (t = -0.5) sees exactly fov/2 above the axis
    a, b = pixels_to_directions(-0.5, 31.5, fov=fov, resolution=res)
    assert np.arctan2(-b, np.sqrt(1 - a * a - b * b)) == pytest.approx(fov / 2)
    assert focal_length_px(fov, res) == pytest.approx(24 / np.tan(fov / 2))


@pytest.mark.parametrize("x, y", [(0.0, 0.0), (0.4e-3, -0.25e-3), (-0.3e-3, 0.2e-3)])
def test_point_sources_land_where_eq_4_6_predicts(x, y):
    z, res, fov = 0.05, (48, 64), np.deg2rad(2.0)
    u = spherical_wave((N, N), pitch=P, wavelength=LAM, source=(x, y, -z), dtype=np.complex128)
    img = render_aperture(u, pitch=P, wavelength=LAM, focal_length=z, fov=fov, resolution=res)
    f_px = (res[0] / 2) / np.tan(fov / 2)
    t_pred = (res[0] - 1) / 2 - f_px * y / z  # pinhole projection, independent of Eq. 4.6 code
    s_pred = (res[1] - 1) / 2 + f_px * x / z
    tc, sc = centroid(img)
    assert abs(tc - t_pred) < 0.5 and abs(sc - s_pred) < 0.5


def rayleigh_profile(sep_factor):
    """Two incoherent points at infinity, separated by sep_factor · λ/W, through a square aperture."""
    w_ap = N * P
    d_alpha = sep_factor * LAM / w_ap
    res, fov = (9, 121), 2 * np.arctan(4.5 * (LAM / w_ap) / 10 / 1.0)  # 10 pixels per λ/W
    img = 0
    for a in (-d_alpha / 2, d_alpha / 2):
        u = plane_wave((N, N), pitch=P, wavelength=LAM, direction=(a, 0.0), dtype=np.complex128)
        img = img + render_aperture(u, pitch=P, wavelength=LAM, fov=fov, resolution=res,
                                    apodize=None, padding=8)
    return img[4]


def test_rayleigh_separation_resolved_closer_not():
    row = rayleigh_profile(1.0)
    mid = row[60]
    peak = row.max()
    # the dip of two sinc² at their zero spacing: 1 - 2 sinc²(1/2) = 1 - 8/π² = 18.9 %
    assert 1 - mid / peak == pytest.approx(1 - 8 / np.pi**2, abs=0.01)
    row = rayleigh_profile(0.7)
    assert row[60] >= row.max() * (1 - 1e-3)  # no dip in the middle


def test_plane_wave_peak_is_one():
    u = plane_wave((64, 64), pitch=P, wavelength=LAM)
    img = render_aperture(u, pitch=P, wavelength=LAM, fov=np.deg2rad(1), resolution=(9, 9),
                          padding=1)
    assert img[4, 4] == pytest.approx(1.0, rel=1e-5)


def test_thin_lens_collimates_point_at_focal_distance():
    f = 0.05
    u = spherical_wave((N, N), pitch=P, wavelength=LAM, source=(0, 0, -f), dtype=np.complex128)
    y, x = grid((N, N), P)
    r = np.sqrt(x * x + y * y + f * f)
    out = u * thin_lens((N, N), pitch=P, wavelength=LAM, focal_length=f, dtype=np.complex128)
    np.testing.assert_allclose(out, 1 / r, rtol=1e-9)  # Eq. 4.9
    out32 = u * thin_lens((N, N), pitch=P, wavelength=LAM, focal_length=f)
    assert np.abs(np.angle(out32 * r)).max() < 1e-3


def test_apertures_and_apodization():
    m = aperture_mask((64, 64), pitch=1.0, size=(10.0, 20.0), kind="rectangular")
    assert m.sum() == 200
    c = aperture_mask((64, 64), pitch=1.0, size=30.0)
    assert abs(c.sum() - np.pi * 15**2) / (np.pi * 15**2) < 0.02
    img = np.zeros((4, 4))
    img[0, 3] = 1.0  # top-right pixel: +x, +y
    m = aperture_mask((64, 64), pitch=1.0, size=32.0, kind="image", image=img)
    y, x = grid((64, 64), 1.0)
    yy, xx = np.broadcast_arrays(y, x)
    assert xx[m > 0.9].mean() > 8 and yy[m > 0.9].mean() > 8
    w = apodization((65, 65), pitch=1.0, size=32.0)
    assert w[32, 32] == pytest.approx(1.0) and w[32, 32 + 16] == pytest.approx(0.0, abs=1e-6)
    assert w[32, 32 + 8] == pytest.approx(np.cos(np.pi / 4), rel=1e-6)
    with pytest.raises(ValueError, match="kind"):
        aperture_mask((4, 4), pitch=1.0, size=2.0, kind="hexagon")
    with pytest.raises(ValueError, match="focal_length"):
        thin_lens((4, 4), pitch=1.0, wavelength=1e-6, focal_length=0.0)
    with pytest.raises(ValueError, match="fov"):
        focal_length_px(np.pi, (4, 4))
