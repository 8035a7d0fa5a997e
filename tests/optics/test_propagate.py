"""propagate() against truths it does not compute itself: the direct RS sum, the exact
on-axis field of a disk, the Airy pattern, analytic spherical waves, round trips."""

import numpy as np
import pytest
from scipy.special import j1

from stages.optics.camera import aperture_mask, thin_lens
from stages.optics.propagate import propagate
from stages.optics.sampling import SamplingError
from stages.optics.waves import grid


def direct_rs(u, pitch, wavelength, z, offset):
    """Eq. 3.21 summed directly, O(N^4), with the exact first RS kernel (1 + i/(kr))."""
    n = u.shape[0]
    k = 2 * np.pi / wavelength
    i = np.arange(n)
    yi, xi = np.meshgrid(i, i, indexing="ij")
    out = np.zeros(u.shape, complex)
    for a in range(n):
        for b in range(n):
            dy = (a - yi) * pitch + offset[1]
            dx = (b - xi) * pitch + offset[0]
            r = np.sqrt(dx * dx + dy * dy + z * z)
            out[a, b] = np.sum(u * z / (1j * wavelength) * pitch**2 * np.exp(1j * k * r) / r**2
                               * (1 + 1j / (k * r)))
    return out


@pytest.fixture(scope="module")
def random_field():
    rng = np.random.default_rng(3)
    return rng.standard_normal((48, 48)) + 1j * rng.standard_normal((48, 48))


@pytest.mark.parametrize("offset", [(0.0, 0.0), (13e-6, -7e-6)])
def test_rs_equals_direct_sum(random_field, offset):
    p, lam, z = 2e-6, 0.5e-6, 1e-3
    truth = direct_rs(random_field, p, lam, z, offset)
    for dtype, tol in ((np.complex128, 1e-10), (np.complex64, 1e-5)):
        got = propagate(random_field.astype(dtype), pitch=p, wavelength=lam, distance=z,
                        method="rs", offset=offset)
        assert got.dtype == dtype
        assert np.linalg.norm(got - truth) / np.linalg.norm(truth) < tol


@pytest.fixture(scope="module")
def disk():
    n, p, a = 1024, 2e-6, 0.5e-3
    y, x = grid((n, n), p)
    return ((x * x + y * y) <= a * a).astype(np.complex64), p, a


def on_axis_disk(z, a, lam):
    k = 2 * np.pi / lam
    r = np.hypot(z, a)
    return abs(np.exp(1j * k * z) - z / r * np.exp(1j * k * r)) ** 2


@pytest.mark.parametrize("z, tol", [(10.204e-3, 3.5e-3), (26.316e-3, 4e-4), (55.556e-3, 1e-4),
                                    (100e-3, 3e-5)])
def test_disk_on_axis_rs(disk, z, tol):
    u, p, a = disk
    lam = 0.5e-6
    got = propagate(u, pitch=p, wavelength=lam, distance=z, method="rs")
    n = u.shape[0]
    i0 = on_axis_disk(z, a, lam)
    assert abs(abs(got[n // 2, n // 2]) ** 2 - i0) / i0 < tol


def test_disk_on_axis_asm(disk):
    u, p, a = disk
    lam, z = 0.5e-6, 100e-3
    got = propagate(u, pitch=p, wavelength=lam, distance=z, method="asm")
    n = u.shape[0]
    i0 = on_axis_disk(z, a, lam)
    assert abs(abs(got[n // 2, n // 2]) ** 2 - i0) / i0 < 1e-3


def gaussian(n, p, w0, center=(0.0, 0.0)):
    y, x = grid((n, n), p)
    return np.exp(-((x - center[0]) ** 2 + (y - center[1]) ** 2) / w0**2).astype(np.complex128)


@pytest.mark.parametrize("method", ["asm", "fourier_shift", "fresnel"])
def test_round_trip(method):
    n, p, lam, z = 128, 2e-6, 0.5e-6, 0.4e-3
    u = gaussian(n, p, 12e-6)
    fwd = propagate(u, pitch=p, wavelength=lam, distance=z, method=method, padding=3)
    back = propagate(fwd, pitch=p, wavelength=lam, distance=-z, method=method, padding=3)
    assert np.linalg.norm(back - u) / np.linalg.norm(u) < 1e-6
    assert np.linalg.norm(fwd - u) / np.linalg.norm(u) > 0.1  # it did move


def test_round_trip_rs():
    # rs at its sampling limit: the Gaussian spreads to ~0.2 of the window and stays inside.
    n, p, lam, z = 128, 2e-6, 0.5e-6, 2.1e-3
    u = gaussian(n, p, 12e-6)
    fwd = propagate(u, pitch=p, wavelength=lam, distance=z, method="rs")
    back = propagate(fwd, pitch=p, wavelength=lam, distance=-z, method="rs")
    assert np.linalg.norm(back - u) / np.linalg.norm(u) < 1e-6


@pytest.mark.parametrize("method", ["rs", "asm"])
def test_energy_conserved_inside_window(method):
    n, p, lam, z = 128, 2e-6, 0.5e-6, 2.1e-3
    u = gaussian(n, p, 12e-6)
    out = propagate(u, pitch=p, wavelength=lam, distance=z, method=method)
    e0, e1 = np.sum(abs(u) ** 2), np.sum(abs(out) ** 2)
    assert abs(e1 / e0 - 1) < 1e-3


@pytest.mark.parametrize("method, offset, tol", [
    ("fourier_shift", (12.5e-6, -9e-6), 1e-7), ("fourier_shift", (0.0, 0.0), 1e-7),
    ("asm", (0.0, 0.0), 1e-7), ("fresnel", (0.0, 0.0), 2e-3)])
def test_spectral_methods_match_direct_sum_on_smooth_field(method, offset, tol):
    """On a smooth field well inside the window the sampled RS sum is the continuous
    integral, so asm / fourier_shift (exact) must agree with it, fresnel to its paraxial error."""
    n, p, lam, z = 48, 2e-6, 0.5e-6, 0.5e-3
    u = gaussian(n, p, 6e-6, center=(-5e-6, 3e-6))
    truth = direct_rs(u, p, lam, z, offset)
    got = propagate(u, pitch=p, wavelength=lam, distance=z, method=method, offset=offset, padding=4)
    assert np.linalg.norm(got - truth) / np.linalg.norm(truth) < tol


def test_thin_lens_focuses_airy_pattern():
    n, p, lam, f, diam = 256, 4e-6, 0.5e-6, 52e-3, 0.8e-3
    u = aperture_mask((n, n), pitch=p, size=diam) * thin_lens((n, n), pitch=p, wavelength=lam,
                                                               focal_length=f, dtype=np.complex128)
    got = propagate(u, pitch=p, wavelength=lam, distance=f, method="rs")
    inten = abs(got) ** 2
    row = inten[n // 2, n // 2:]
    first_min = np.argmax((row[1:-1] < row[:-2]) & (row[1:-1] < row[2:])) + 1
    assert abs(first_min * p - 1.22 * lam * f / diam) <= p
    # analytic peak (Fraunhofer, unit plane wave): (π a² / (λ f))²
    area = np.pi * (diam / 2) ** 2
    peak = (area / (lam * f)) ** 2
    assert abs(inten[n // 2, n // 2] / peak - 1) < 0.01
    # and the ring profile is the Airy pattern within 2 % of the peak near the core
    xs = np.arange(len(row)) * p
    v = np.pi * diam * xs / (lam * f)
    airy = peak * np.where(v == 0, 1.0, (2 * j1(v) / np.where(v == 0, 1, v)) ** 2)
    assert np.max(abs(row[:30] - airy[:30])) / peak < 0.02


def test_zero_distance_is_identity_and_leading_axes():
    rng = np.random.default_rng(0)
    u = (rng.standard_normal((2, 3, 16, 16)) + 0j).astype(np.complex64)
    assert np.array_equal(propagate(u, pitch=1e-6, wavelength=5e-7, distance=0.0), u)
    z = 1e-3
    got = propagate(u, pitch=8e-6, wavelength=5e-7, distance=z, method="asm")
    one = propagate(u[1, 2], pitch=8e-6, wavelength=5e-7, distance=z, method="asm")
    np.testing.assert_allclose(got[1, 2], one, rtol=0, atol=1e-6)


def gaussian_beam(shape, p, lam, w0, z):
    """Paraxial Gaussian beam exp(-r^2/w0^2) at z = 0, evaluated at z (exact Fresnel result)."""
    k = 2 * np.pi / lam
    q0 = -1j * np.pi * w0**2 / lam  # exp(-r^2/w0^2) = exp(i k r^2 / (2 q0))
    y, x = grid(shape, p)
    return q0 / (q0 + z) * np.exp(1j * k * z) * np.exp(1j * k * (x * x + y * y) / (2 * (q0 + z)))


def test_fresnel_matches_paraxial_gaussian_beam():
    n, p, lam, z, w0 = 256, 2e-6, 0.5e-6, 3e-3, 20e-6
    got = propagate(gaussian(n, p, w0), pitch=p, wavelength=lam, distance=z, method="fresnel")
    truth = gaussian_beam((n, n), p, lam, w0, z)
    assert np.linalg.norm(got - truth) / np.linalg.norm(truth) < 1e-6


@pytest.mark.parametrize("new_pitch, shape", [(1e-6, (320, 320)), (4e-6, (48, 48)), (2e-6, (96, 160))])
def test_resampled_target_matches_gaussian_beam(new_pitch, shape):
    """Fig. 3.6: finer / coarser / differently sized target grids against the analytic beam."""
    n, p, lam, z, w0 = 128, 2e-6, 0.5e-6, 1e-3, 16e-6
    got = propagate(gaussian(n, p, w0), pitch=p, wavelength=lam, distance=z, method="fresnel",
                    new_pitch=new_pitch, shape=shape)
    truth = gaussian_beam(shape, new_pitch, lam, w0, z)
    assert got.shape == shape
    assert np.linalg.norm(got - truth) / np.linalg.norm(truth) < 1e-5


# --- bad input -----------------------------------------------------------------------------

def test_bad_scalars_name_the_parameter():
    u = np.ones((16, 16), np.complex64)
    with pytest.raises(ValueError, match="wavelength"):
        propagate(u, pitch=1e-6, wavelength=0.0, distance=1e-3)
    with pytest.raises(ValueError, match="pitch"):
        propagate(u, pitch=-1e-6, wavelength=5e-7, distance=1e-3)
    with pytest.raises(ValueError, match="method"):
        propagate(u, pitch=1e-6, wavelength=5e-7, distance=1e-3, method="fraunhofer")
    with pytest.raises(ValueError, match="offset"):
        propagate(u, pitch=1e-6, wavelength=5e-7, distance=1e-3, method="asm", offset=(1e-6, 0))
    with pytest.raises(ValueError, match="distance"):
        propagate(u, pitch=1e-6, wavelength=5e-7, distance=np.nan)


def test_rs_padding_too_small():
    u = np.ones((32, 32), np.complex64)
    with pytest.raises(SamplingError, match=r"padding=1.5.*padding >= 1.96"):
        propagate(u, pitch=8e-6, wavelength=5e-7, distance=1.0, method="rs", padding=1.5)


def test_rs_undersampled_kernel_says_what_works():
    n, p, lam = 64, 8e-6, 0.5e-6
    u = np.ones((n, n), np.complex64)
    with pytest.raises(SamplingError, match="distance=0.001") as info:
        propagate(u, pitch=p, wavelength=lam, distance=1e-3, method="rs")
    msg = str(info.value)
    z_min = float(msg.split("|distance| >= ")[1].split(" m")[0])
    rho = n * p / 2
    assert z_min == pytest.approx(rho * np.sqrt(4 * p * p / lam**2 - 1), rel=1e-3)
    propagate(u, pitch=p, wavelength=lam, distance=z_min * 1.001, method="rs")  # works
    propagate(u, pitch=p, wavelength=lam, distance=1e-3, method="asm")  # asm is fine there


def test_fourier_shift_needs_padding_with_distance():
    n, p, lam, z = 64, 8e-6, 0.5e-6, 0.05
    u = np.ones((n, n), np.complex64)
    with pytest.raises(SamplingError, match="padding") as info:
        propagate(u, pitch=p, wavelength=lam, distance=z, method="fourier_shift", padding=2)
    need = float(str(info.value).split("use padding >= ")[1].split(",")[0])
    s = lam / (2 * p)
    assert need == pytest.approx(1 + z * s / np.sqrt(1 - s * s) / (n * p), abs=0.011)
    propagate(u, pitch=p, wavelength=lam, distance=z, method="fourier_shift", padding=need)


def test_rs_rectangular_grid_and_pitch_equals_direct_sum():
    """Non-square shape (odd rows) and pitch (py != px), with an offset: the axes stay apart."""
    rng = np.random.default_rng(5)
    ny, nx, py, px, lam, z, (x0, y0) = 15, 22, 3e-6, 2e-6, 0.5e-6, 2e-3, (7e-6, -4e-6)
    u = rng.standard_normal((ny, nx)) + 1j * rng.standard_normal((ny, nx))
    k = 2 * np.pi / lam
    yi, xi = np.meshgrid(np.arange(ny), np.arange(nx), indexing="ij")
    truth = np.zeros_like(u)
    for a in range(ny):
        for b in range(nx):
            r = np.sqrt(((b - xi) * px + x0) ** 2 + ((a - yi) * py + y0) ** 2 + z * z)
            truth[a, b] = np.sum(u * z / (1j * lam) * py * px * np.exp(1j * k * r) / r**2
                                 * (1 + 1j / (k * r)))
    got = propagate(u, pitch=(py, px), wavelength=lam, distance=z, method="rs", offset=(x0, y0))
    assert np.linalg.norm(got - truth) / np.linalg.norm(truth) < 1e-10
    fs = propagate(u, pitch=(py, px), wavelength=lam, distance=z, method="fourier_shift",
                   offset=(x0, y0), padding=8)
    flipped = propagate(u.T, pitch=(px, py), wavelength=lam, distance=z, method="fourier_shift",
                        offset=(y0, x0), padding=8)
    np.testing.assert_allclose(flipped.T, fs, atol=1e-12 * np.abs(fs).max())
