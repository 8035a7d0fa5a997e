"""Elementary waves (Eq. 3.5, 3.6) and the float32 phase split."""

import numpy as np
import pytest

from stages.optics.waves import accurate_phase, grid, plane_wave, spherical_phase, spherical_wave


def test_grid_convention():
    y, x = grid((4, 6), (2.0, 3.0))
    assert y.shape == (4, 1) and x.shape == (1, 6)
    np.testing.assert_array_equal(y[:, 0], [-4.0, -2.0, 0.0, 2.0])
    np.testing.assert_array_equal(x[0], [-9.0, -6.0, -3.0, 0.0, 3.0, 6.0])


def test_spherical_wave_float32_keeps_phase_at_10cm():
    shape, p, lam, src = (64, 64), 8e-6, 633e-9, (1e-4, -2e-4, -0.1)
    exact = spherical_wave(shape, pitch=p, wavelength=lam, source=src, dtype=np.complex128,
                           amplitude=2.0, phase=0.3)
    fast = spherical_wave(shape, pitch=p, wavelength=lam, source=src, amplitude=2.0, phase=0.3)
    assert fast.dtype == np.complex64
    rel = np.abs(fast - exact) / np.abs(exact)
    assert rel.max() < 1e-4
    # a naive float32 k*r is far off at this distance (the reason for the split)
    y, x = grid(shape, p)
    r32 = np.sqrt(((x - src[0]) ** 2 + (y - src[1]) ** 2 + src[2] ** 2)).astype(np.float32)
    naive = np.exp(1j * (np.float32(2 * np.pi / lam) * r32 + np.float32(0.3))) * 2 / r32
    assert (np.abs(naive - exact) / np.abs(exact)).max() > 1e-2


def test_spherical_wave_is_eq_3_5():
    shape, p, lam, src = (8, 8), 1e-6, 5e-7, (0.0, 0.0, -1e-3)
    u = spherical_wave(shape, pitch=p, wavelength=lam, source=src, dtype=np.complex128,
                       amplitude=3.0, phase=1.0)
    y, x = grid(shape, p)
    r = np.sqrt(x * x + y * y + 1e-6)
    np.testing.assert_allclose(u, 3.0 * np.exp(1j * (2 * np.pi / lam * r + 1.0)) / r, rtol=1e-9)


def test_accurate_phase_on_arbitrary_points():
    rng = np.random.default_rng(0)
    k, dz = 2 * np.pi / 532e-9, -0.15
    rho2 = rng.uniform(0, 1e-4, 1000) ** 2
    got = accurate_phase(k, dz, rho2).astype(np.float64)
    truth = np.mod(k * np.sqrt(rho2 + dz * dz), 2 * np.pi)
    err = np.angle(np.exp(1j * (got - truth)))
    assert np.abs(err).max() < 1e-3
    ph, r = spherical_phase(np.array([0.0, 1e-3]), np.array([0.0, 0.0]), wavelength=532e-9,
                            source=(0.0, 0.0, dz))
    np.testing.assert_allclose(r, [0.15, np.hypot(0.15, 1e-3)], rtol=1e-6)


def test_plane_wave_direction_and_spectrum_peak():
    n, p, lam = 64, 1e-6, 0.5e-6
    alpha = 5 * lam / (n * p)  # exactly on FFT bin 5
    u = plane_wave((n, n), pitch=p, wavelength=lam, direction=(alpha, 0.0), amplitude=2.0)
    y, x = grid((n, n), p)
    np.testing.assert_allclose(u, 2 * np.exp(2j * np.pi * alpha / lam * x) * np.ones_like(y), atol=1e-5)
    spec = np.fft.fft2(u)
    assert np.unravel_index(np.argmax(abs(spec)), spec.shape) == (0, 5)


def test_bad_input():
    with pytest.raises(ValueError, match="wavelength"):
        spherical_wave((4, 4), pitch=1e-6, wavelength=0, source=(0, 0, -1))
    with pytest.raises(ValueError, match="z0=0"):
        spherical_wave((4, 4), pitch=1e-6, wavelength=5e-7, source=(0, 0, 0))
    with pytest.raises(ValueError, match="evanescent"):
        plane_wave((4, 4), pitch=1e-6, wavelength=5e-7, direction=(0.8, 0.8))
    with pytest.raises(ValueError, match="pitch"):
        grid((4, 4), 0.0)
