"""The wavefield on a camera aperture placed anywhere in front of a hologram (Sect. 4.2 step 3).

Three cases, cheapest first: an aperture in the hologram plane (a crop), a parallel aperture
at distance z (angular-spectrum propagation of the region the camera can see, with the
sub-sample lateral offset applied as a Fourier shift, Sect. 3.3.5/3.3.6), and a tilted
aperture (rotation of the angular spectrum, linear interpolation, backward waves zeroed,
Sect. 3.3.5).

Notes
-----
Written here because ``stages.optics.propagate`` (``propagate``, ``propagate_tilted``) did not
exist yet when the render stage was built; the transfer function is the band-limited angular
spectrum (Matsushima & Shimobaba 2009, doi:10.1364/OE.17.019662).
"""

from __future__ import annotations

import math

import numba
import numpy as np
import scipy.fft
from scipy.ndimage import map_coordinates

_WORKERS = 2


def read_window(read, holo_shape, pitch, centre, n):
    """An (n, n) window of the hologram centred (to the nearest sample) on ``centre`` = (x, y) m.

    ``read(rows, cols)`` returns hologram samples for slices clipped to the hologram; samples
    outside the hologram are zero. Returns (window, (x0, y0)): the window's centre sample position.
    """
    ny, nx = holo_shape
    i0 = int(round(centre[1] / pitch + ny / 2 - n / 2))
    j0 = int(round(centre[0] / pitch + nx / 2 - n / 2))
    out = np.zeros((n, n), np.complex64)
    r0, r1 = max(i0, 0), min(i0 + n, ny)
    c0, c1 = max(j0, 0), min(j0 + n, nx)
    if r1 > r0 and c1 > c0:
        out[r0 - i0:r1 - i0, c0 - j0:c1 - j0] = read(slice(r0, r1), slice(c0, c1))
    return out, ((j0 + n / 2 - nx / 2) * pitch, (i0 + n / 2 - ny / 2) * pitch)


def _freqs(n, pitch):
    return scipy.fft.fftfreq(n, pitch)


@numba.njit(parallel=True, cache=True)
def _asm_kernel(f, inv_l2, distance, flim, out):
    n = f.shape[0]
    for i in numba.prange(n):
        fy = f[i]
        for j in range(n):
            fx = f[j]
            arg = inv_l2 - fx * fx - fy * fy
            if arg <= 0 or abs(fx) > flim or abs(fy) > flim:
                out[i, j] = 0
            else:
                ph = (2 * math.pi * math.sqrt(arg) * distance) % (2 * math.pi)
                out[i, j] = complex(math.cos(ph), math.sin(ph))


def asm_transfer(n, pitch, wavelength, distance):
    """Band-limited angular-spectrum transfer function on an (n, n) FFT grid (unshifted order).

    H = exp(i 2 pi z sqrt(1/lambda^2 - fx^2 - fy^2)), zero for evanescent waves and beyond the
    band limit |f| <= 1 / (lambda sqrt((2 df z)^2 + 1)) that keeps the padded grid alias-free.
    """
    f = _freqs(n, pitch)
    df = 1.0 / (n * pitch)
    out = np.empty((n, n), np.complex64)
    _asm_kernel(f, 1.0 / wavelength ** 2, float(distance), 1.0 / (wavelength * math.sqrt((2 * df * distance) ** 2 + 1)),
                out)
    return out


def parallel_field(read, holo_shape, pitch, wavelength, centre, distance, n, sin_max):
    """Field on an (n, n) grid of a plane parallel to the hologram at ``distance`` >= 0 m,
    centred on ``centre`` = (x, y) m.

    The hologram region read is the aperture widened by 2 distance tan(theta), theta the
    largest angle the camera images (``sin_max``); it is propagated with the angular spectrum
    (2x zero padding) and shifted by the sub-sample remainder of ``centre``.
    """
    if distance == 0:
        return read_window(read, holo_shape, pitch, centre, n)[0]
    tan = sin_max / math.sqrt(max(1 - sin_max ** 2, 1e-12))
    reach = int(math.ceil(distance * tan / pitch)) + 1
    # The window need not extend past the hologram: half-width = the farther hologram edge seen
    # from the camera, at most n/2 + reach (and at least the aperture).
    ci = centre[1] / pitch + holo_shape[0] / 2
    cj = centre[0] / pitch + holo_shape[1] / 2
    edge = max(ci, holo_shape[0] - ci, cj, holo_shape[1] - cj)
    half = max(n / 2, min(n / 2 + reach, edge + 1))
    m = int(math.ceil(half)) * 2
    window, (wx0, wy0) = read_window(read, holo_shape, pitch, centre, m)
    size = scipy.fft.next_fast_len(2 * m)
    spec = scipy.fft.fft2(window, s=(size, size), workers=_WORKERS)
    f = _freqs(size, pitch)
    shift_x, shift_y = centre[0] - wx0, centre[1] - wy0
    ramp = np.exp(2j * np.pi * (f[None, :] * shift_x + f[:, None] * shift_y)).astype(np.complex64)
    spec *= asm_transfer(size, pitch, wavelength, distance) * ramp
    out = scipy.fft.ifft2(spec, workers=_WORKERS)[:m, :m]
    c = (m - n) // 2
    return np.ascontiguousarray(out[c:c + n, c:c + n], dtype=np.complex64)


def tilted_field(read, holo_shape, pitch, wavelength, pose, n, sin_max):
    """Field on an (n, n) aperture grid in the camera's local frame (tilted plane, Sect. 3.3.5).

    The field on the parallel plane through the camera centre (2n wide, so the tilted aperture's
    depth excursion stays inside it) is Fourier transformed (2x padding for the interpolation),
    its angular spectrum resampled at the world frequencies of the local plane waves (linear
    interpolation of real and imaginary parts; backward and evanescent waves zeroed), with the
    Jacobian |n_z / n'_z| of the change of variables, and transformed back.
    """
    big = 2 * n
    up = parallel_field(read, holo_shape, pitch, wavelength, pose.position[:2], pose.position[2], big, sin_max)
    size = scipy.fft.next_fast_len(2 * big)
    spec = scipy.fft.fftshift(scipy.fft.fft2(up, s=(size, size), workers=_WORKERS))
    # The parallel grid's centre sample sits at index big/2; express the spectrum relative to it.
    f_src = scipy.fft.fftshift(_freqs(size, pitch))
    spec *= np.exp(2j * np.pi * (f_src[None, :] + f_src[:, None]) * (big / 2) * pitch).astype(np.complex64)
    f_loc = scipy.fft.fftshift(_freqs(big, pitch))
    a_loc = wavelength * f_loc[None, :] * np.ones((big, 1))
    b_loc = wavelength * f_loc[:, None] * np.ones((1, big))
    g_loc = 1 - a_loc ** 2 - b_loc ** 2
    c_loc = np.sqrt(np.maximum(g_loc, 0))
    rot = pose.rotation()  # rows: local axes in world coordinates
    d = a_loc[..., None] * rot[0] + b_loc[..., None] * rot[1] + c_loc[..., None] * rot[2]
    valid = (g_loc > 0) & (d[..., 2] > 0)
    df = 1.0 / (size * pitch)
    coords = np.stack([(d[..., 1] / wavelength / df + size // 2).ravel(),
                       (d[..., 0] / wavelength / df + size // 2).ravel()])
    re = map_coordinates(spec.real, coords, order=1, mode="constant").reshape(big, big)
    im = map_coordinates(spec.imag, coords, order=1, mode="constant").reshape(big, big)
    jac = np.where(valid, np.abs(d[..., 2]) / np.maximum(c_loc, 1e-12), 0)
    loc = (re + 1j * im) * jac
    # Back to a spatial grid whose sample big/2 is the camera centre; keep the central n x n.
    loc = loc * np.exp(-2j * np.pi * (f_loc[None, :] + f_loc[:, None]) * (big / 2) * pitch)
    out = scipy.fft.ifft2(scipy.fft.ifftshift(loc), workers=_WORKERS)
    c = (big - n) // 2
    return np.ascontiguousarray(out[c:c + n, c:c + n], dtype=np.complex64)
