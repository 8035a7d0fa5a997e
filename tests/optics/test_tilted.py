"""Angular-spectrum rotation onto tilted planes (Eq. 3.14) against analytic waves."""

import warnings

import numpy as np
import pytest

from stages.optics.propagate import propagate_tilted, rotation_matrix
from stages.optics.waves import grid, plane_wave, spherical_wave

N, P, LAM = 256, 1e-6, 0.5e-6


def world_points(m):
    """World coordinates of the tilted-plane samples (ξ, η) = (i - N//2)·P."""
    y, x = grid((N, N), P)
    return (m[0, 0] * x + m[0, 1] * y, m[1, 0] * x + m[1, 1] * y, m[2, 0] * x + m[2, 1] * y)


def test_rotation_matrix_normal():
    th = 0.3
    m = rotation_matrix(0.0, th)
    np.testing.assert_allclose(m @ [0, 0, 1], [np.sin(th), 0, np.cos(th)], atol=1e-15)
    np.testing.assert_allclose(m @ m.T, np.eye(3), atol=1e-15)


@pytest.mark.parametrize("deg, order", [(5, 3), (10, 3), (10, 1)])
def test_plane_wave_at_tilt_becomes_uniform(deg, order):
    th = np.deg2rad(deg)
    u = plane_wave((N, N), pitch=P, wavelength=LAM, direction=(np.sin(th), 0.0))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = propagate_tilted(u, pitch=P, wavelength=LAM, rotation=(0.0, th), order=order)
    c = got[N // 4:3 * N // 4, N // 4:3 * N // 4]
    phase = np.angle(c * np.conj(c.mean()))
    assert np.sqrt(np.mean(phase**2)) < 0.05


@pytest.mark.parametrize("about_x, about_y", [(0.0, np.deg2rad(10)), (np.deg2rad(-7), np.deg2rad(4))])
def test_point_source_matches_spherical_wave_on_tilted_plane(about_x, about_y):
    z0 = -20e-3
    u = spherical_wave((N, N), pitch=P, wavelength=LAM, source=(0, 0, z0), dtype=np.complex128)
    m = rotation_matrix(about_x, about_y)
    got = propagate_tilted(u, pitch=P, wavelength=LAM, rotation=m)
    x, y, z = world_points(m)
    r = np.sqrt(x**2 + y**2 + (z - z0) ** 2)
    truth = np.exp(2j * np.pi / LAM * r) / r
    c = slice(N // 4, 3 * N // 4)  # the window's truncated edge diffracts into the border
    assert np.linalg.norm((got - truth)[c, c]) / np.linalg.norm(truth[c, c]) < 1e-2


def test_tilt_then_distance_matches_spherical_wave():
    z0, d = -20e-3, 0.3e-3  # the light crosses the tilted frame at 8°: 42 µm sideways
    u = spherical_wave((N, N), pitch=P, wavelength=LAM, source=(0, 0, z0), dtype=np.complex128)
    m = rotation_matrix(0.0, np.deg2rad(8))
    got = propagate_tilted(u, pitch=P, wavelength=LAM, rotation=m, distance=d, method="asm")
    x, y, z = world_points(m)
    normal = m @ [0, 0, 1]
    x, y, z = x + d * normal[0], y + d * normal[1], z + d * normal[2]
    r = np.sqrt(x**2 + y**2 + (z - z0) ** 2)
    truth = np.exp(2j * np.pi / LAM * r) / r
    c = slice(3 * N // 8, 5 * N // 8)
    assert np.linalg.norm((got - truth)[c, c]) / np.linalg.norm(truth[c, c]) < 1e-2


def test_zero_rotation_is_identity():
    rng = np.random.default_rng(1)
    u = rng.standard_normal((32, 32)) + 1j * rng.standard_normal((32, 32))
    got = propagate_tilted(u, pitch=P, wavelength=LAM, rotation=np.eye(3))
    np.testing.assert_allclose(got, u, atol=1e-12)


def test_undersampling_warns_with_numbers():
    th = np.deg2rad(10)
    # on-axis wave at a coarse pitch: after a 10 degree tilt its carrier sin(th)/λ = 3.5e5 1/m
    # lies beyond the Nyquist frequency 1/(2·4 µm) = 1.25e5 1/m of the tilted plane.
    u = plane_wave((64, 64), pitch=4e-6, wavelength=LAM)
    pattern = r"undersamples: .*% .*Nyquist frequency .*1\.25e\+05.* pitch <= "
    with pytest.warns(UserWarning, match=pattern) as rec:
        propagate_tilted(u, pitch=4e-6, wavelength=LAM, rotation=(0.0, th))
    msg = str(rec[0].message)
    p_max = float(msg.split("pitch <= ")[1].split(" m")[0])
    assert p_max == pytest.approx(LAM / (2 * np.sin(th)), rel=0.05)


def test_bad_input():
    u = np.ones((16, 16), complex)
    with pytest.raises(ValueError, match="square"):
        propagate_tilted(u, pitch=(1e-6, 2e-6), wavelength=LAM, rotation=(0, 0.1))
    with pytest.raises(ValueError, match="rotation"):
        propagate_tilted(u, pitch=1e-6, wavelength=LAM, rotation=np.ones((3, 3)))
    with pytest.raises(ValueError, match="wavelength"):
        propagate_tilted(u, pitch=1e-6, wavelength=-1.0, rotation=(0, 0.1))
