"""Image formation of the wave camera (thesis Sect. 4.2 step 4, Sect. 4.4.1).

U(P') on the aperture -> aperture mask and cosine apodization -> thin lens
L = exp(-i k sqrt(x^2 + y^2 + f^2)) (Eq. 4.8, image plane at infinity) -> FFT (plane-wave
decomposition) -> intensities at the direction cosines of the pixels (Eq. 4.6, bilinear).

Radiometry: with the intensity scaled by Omega_src p^2 / (lambda^2 sum w^2), a point source
whose wave reaches the aperture with amplitude sqrt(I) contributes I Omega_src / Omega_px
summed over the image, so a surface with one source per solid angle Omega_src renders at
its ray intensity I. Omega_src is measured in direction-cosine area: the light field's pixel
solid angle cos^3(theta) / f_px^2 (``source_solid_angle`` = 1/f_px^2 is stored by the hologram
stage; without it one source per render pixel is assumed). Pixel values are averages of the
spectrum intensity over the pixel (box of 1/f_px), not point samples.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import scipy.fft
from scipy.ndimage import convolve1d, map_coordinates, uniform_filter1d

from stages.holo.pointsum import _sincos

APERTURE_SHAPES = ("circular", "rectangular")
APODIZATIONS = ("cosine", "none")


@numba.njit(parallel=True, fastmath=True, cache=True)
def _pupil_kernel(field, out, pitch, half, circular, cosine, kf_mod, k, f, w2_rows):
    n = field.shape[0]
    for i in numba.prange(n):
        w2_rows[i] = 0
        y = (np.float32(i) - np.float32(n / 2)) * pitch
        for j in range(n):
            x = (np.float32(j) - np.float32(n / 2)) * pitch
            if circular:
                rho = math.sqrt(x * x + y * y)
                inside = rho <= half
                w = math.cos(np.float32(math.pi / 2) * rho / half) if cosine else np.float32(1.0)
            else:
                inside = abs(x) <= half and abs(y) <= half
                w = (math.cos(np.float32(math.pi / 2) * x / half) * math.cos(np.float32(math.pi / 2) * y / half)
                     if cosine else np.float32(1.0))
            if not inside:
                out[i, j] = 0
                continue
            w2_rows[i] += w * w
            rho2 = x * x + y * y
            phase = -(kf_mod + k * rho2 / (math.sqrt(rho2 + f * f) + f))
            sn, cs = _sincos(phase)
            v = field[i, j]
            out[i, j] = complex(w * (v.real * cs - v.imag * sn), w * (v.real * sn + v.imag * cs))


def pupil(field, *, pitch, wavelength, focal_length, aperture, shape="circular", apodization="cosine"):
    """Aperture mask x apodization x thin lens applied to an (n, n) aperture field.

    Parameters
    ----------
    field : ndarray, shape (n, n), complex
        Field on the aperture, centre sample n/2 on the optical axis.
    focal_length : float
        f of Eq. 4.8 (m): a point at distance f becomes a plane wave (image at infinity).
    aperture : float
        Diameter (circular) or side (rectangular) in metres.
    shape : {"circular", "rectangular"}
    apodization : {"cosine", "none"}
        Cosine window, 1 at the centre and 0 at the border (Sect. 4.4.1, Fig. 4.9).

    Returns
    -------
    g : ndarray (n, n) complex64, and the window's sum of squares sum w^2 (for the radiometry).
    """
    field = np.ascontiguousarray(field, np.complex64)
    out = np.empty_like(field)
    k = 2 * np.pi / wavelength
    w2_rows = np.zeros(field.shape[0], np.float64)
    _pupil_kernel(field, out, np.float32(pitch), np.float32(aperture / 2), shape == "circular",
                  apodization == "cosine", np.float32(np.mod(k * focal_length, 2 * np.pi)), np.float32(k),
                  np.float32(focal_length), w2_rows)
    return out, float(w2_rows.sum())


def fft_size(n, *, pitch, wavelength, focal_length_px, limit=16384):
    """FFT size M >= n with direction bins lambda / (M p) at most half a pixel angle 1/f_px."""
    need = int(math.ceil(2 * wavelength * focal_length_px / pitch))
    return scipy.fft.next_fast_len(min(max(n, need), max(n, limit)))


def spectrum_intensity(g, *, size):
    """|FFT(g)|^2 on a (size, size) zero-padded grid, zero frequency at index size // 2 (float32)."""
    spec = scipy.fft.fft2(g, s=(size, size), workers=2)
    inten = spec.real ** 2 + spec.imag ** 2
    return scipy.fft.fftshift(inten).astype(np.float32)


def sample_directions(intensity, *, pitch, wavelength, alpha, beta):
    """Bilinear samples of a centred spectrum intensity at direction cosines (alpha, beta).

    The aperture sample n/2 is the optical axis, so its phase reference adds no tilt; bin
    (iy, ix) of the centred spectrum is the frequency ((iy - M//2), (ix - M//2)) / (M p), i.e.
    direction cosine lambda times that (Sect. 4.4.1).
    """
    size = intensity.shape[0]
    scale = size * pitch / wavelength
    coords = np.stack([(beta * scale + size // 2).ravel(), (alpha * scale + size // 2).ravel()])
    return map_coordinates(intensity, coords, order=1, mode="constant").reshape(alpha.shape)


def box_kernel(width):
    """1-D box of (fractional) ``width`` samples, centred, partial end weights, sum 1."""
    half = int(math.ceil(width / 2 - 0.5))
    i = np.arange(-half, half + 1)
    weights = np.clip(np.minimum(i + 0.5, width / 2) - np.maximum(i - 0.5, -width / 2), 0, None)
    return weights / weights.sum()


def pixel_integrate(intensity, width):
    """Average the spectrum intensity over a pixel's footprint (``width`` bins, separable box).

    Pixel values are then integrals over the pixel (Eq. 4.6's "weighted sum of the directional
    cosines") rather than point samples, which would over-read narrow spots at pixel centres.
    Boxes wider than 3 bins use the nearest odd integer width (running mean, O(1) per bin).
    """
    if width <= 1:
        return intensity
    if width > 3:
        size = 2 * int(round((width - 1) / 2)) + 1
        out = uniform_filter1d(intensity, size, axis=0, mode="constant")
        return uniform_filter1d(out, size, axis=1, mode="constant")
    k = box_kernel(width).astype(np.float32)
    out = convolve1d(intensity, k, axis=0, mode="constant")
    return convolve1d(out, k, axis=1, mode="constant")


def form_image(field, *, pitch, wavelength, focal_length, aperture, shape, apodization, alpha, beta,
               focal_length_px, solid_angle):
    """Intensity image (h, w) float32 of an aperture field (all steps of Sect. 4.4.1)."""
    g, w2 = pupil(field, pitch=pitch, wavelength=wavelength, focal_length=focal_length,
                  aperture=aperture, shape=shape, apodization=apodization)
    size = fft_size(field.shape[0], pitch=pitch, wavelength=wavelength, focal_length_px=focal_length_px)
    inten = spectrum_intensity(g, size=size)
    inten = pixel_integrate(inten, size * pitch / (wavelength * focal_length_px))
    img = sample_directions(inten, pitch=pitch, wavelength=wavelength, alpha=alpha, beta=beta)
    return (img * (solid_angle * pitch ** 2 / (wavelength ** 2 * max(w2, 1e-30)))).astype(np.float32)
