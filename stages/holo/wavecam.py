"""Image formation of the wave camera (thesis Sect. 4.2 step 4, Sect. 4.4.1).

U(P') on the aperture -> aperture mask and cosine apodization -> thin lens
L = exp(-i k sqrt(x^2 + y^2 + f^2)) (Eq. 4.8, image plane at infinity) -> FFT (plane-wave
decomposition) -> intensities integrated over the pixels' footprints (Eq. 4.6).
The lens, mask and window are those of :mod:`stages.optics.camera`.

Radiometry: a pixel reads the spectrum energy of the directions imaged onto it (Eq. 4.6), scaled by Omega_src f_px^2 / (M^2 sum w^2) (M the FFT size, w the pupil
weights). By Parseval a point source whose wave reaches the aperture with amplitude sqrt(I)
then contributes I Omega_src / Omega_px summed over the image, Omega_px = 1/f_px^2 being a
pixel's area in normalised image coordinates; a surface with one source per Omega_src renders
at its ray intensity I. ``source_solid_angle`` = 1/f_px^2 of the light field is stored by the
hologram stage (without it one source per render pixel is assumed).
"""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor
from functools import partial

import numba
import numpy as np
import scipy.fft

from stages.optics.cache import TransferCache
from stages.optics.camera import aperture_mask, apodization as cosine_window, thin_lens
from stages.optics.splat import deposit

APERTURE_SHAPES = ("circular", "rectangular")
APODIZATIONS = ("cosine", "none")
#: Pupils of recent cameras (the views of one workflow share lens and aperture): 128 MiB holds
#: three wavelengths of a 4096-sample aperture.
PUPIL_CACHE = TransferCache(max_bytes=128 * 2**20)


def pupil(n, *, pitch, wavelength, focal_length, aperture, shape="circular", apodization="cosine"):
    """Aperture mask x apodization x thin lens of an (n, n) aperture grid, as one quadrant.

    Parameters
    ----------
    n : int
        Even number of aperture samples per side; sample n/2 is on the optical axis.
    pitch : float
        Sample spacing (m).
    wavelength : float
        λ (m).
    focal_length : float
        f of Eq. 4.8 (m): a point at distance f becomes a plane wave (image at infinity).
    aperture : float
        Diameter (circular) or side (rectangular) in metres.
    shape : {"circular", "rectangular"}
    apodization : {"cosine", "none"}
        Cosine window, 1 at the centre and 0 at the border (Sect. 4.4.1, Fig. 4.9).

    Returns
    -------
    quadrant : ndarray (n/2 + 1, n/2 + 1) complex64
        w · L at x, y = (i - n/2)·pitch, i = 0..n/2 (the quadrant x, y <= 0). The pupil is
        even in x and y, so sample (i, j) of the full grid takes quadrant sample
        (min(i, n - i), min(j, n - j)) (:func:`apply_pupil`).
    w2 : float
        Σ w² over the full (n, n) grid (for the radiometry).

    Notes
    -----
    Cached (:data:`PUPIL_CACHE`, read-only arrays): rendering many views with one lens setting
    builds the pupil once per wavelength.
    """
    key = (int(n), float(pitch), float(wavelength), float(focal_length), float(aperture), shape, apodization)
    return PUPIL_CACHE.get(key, lambda: _pupil(*key))


def _pupil(n, pitch, wavelength, focal_length, aperture, shape, apodization):
    h = n // 2
    q = h + 1
    x0 = (h - q // 2) * pitch   # quadrant sample i at x = (i - h) pitch
    centre = (x0, x0)
    if apodization == "cosine":
        window = partial(cosine_window, (q, q), pitch=pitch, size=aperture, aperture=shape, center=centre)
    else:
        window = partial(aperture_mask, (q, q), pitch=pitch, size=aperture, kind=shape, center=centre)
    # numpy releases the GIL: window and lens side by side on two cores.
    with ThreadPoolExecutor(2) as pool:
        w = pool.submit(window)
        lens = thin_lens((q, q), pitch=pitch, wavelength=wavelength, focal_length=focal_length, center=centre)
        w = w.result()
    mult = np.full(q, 2.0)
    mult[0] = mult[h] = 1.0
    w2 = float(mult @ (w.astype(np.float64) ** 2) @ mult)
    lens *= w
    return lens, w2


@numba.njit(parallel=True, cache=True)
def _apply_pupil(field, quadrant, out):
    n = field.shape[0]
    for i in numba.prange(n):
        qi = min(np.int64(i), n - np.int64(i))
        for j in range(n):
            out[i, j] = field[i, j] * quadrant[qi, min(j, n - j)]


def apply_pupil(field, quadrant, *, size=None, overwrite=False):
    """field · pupil (full grid from :func:`pupil`'s quadrant), zero-padded to (size, size) at the end.

    ``overwrite=True`` allows the product to be written into ``field`` (complex64, contiguous,
    no padding), saving a field-sized allocation.
    """
    n = field.shape[0]
    size = n if size is None else size
    if size == n and overwrite and field.dtype == np.complex64 and field.flags.c_contiguous:
        out = field
    elif size == n:
        out = np.empty((size, size), np.complex64)
    else:
        out = np.zeros((size, size), np.complex64)
    _apply_pupil(np.ascontiguousarray(field, np.complex64), quadrant, out)
    return out


def fft_size(n, *, pitch, wavelength, focal_length_px, limit=16384):
    """FFT size M >= n with direction bins lambda / (M p) at most half a pixel angle 1/f_px."""
    need = int(math.ceil(2 * wavelength * focal_length_px / pitch))
    return scipy.fft.next_fast_len(min(max(n, need), max(n, limit)))


@numba.njit(cache=True, nogil=True)
def _splat(spec, r0, r1, c0, c1, scale, cs, ct, f, out):
    # Every bin of the centred rows r0..r1 / columns c0..c1 adds its energy to the pixel(s) its
    # direction falls on (stages.optics.splat.deposit), its extent being one bin mapped into
    # pixels with the local Jacobian of Eq. 4.6.
    size = spec.shape[0]
    for i in range(r0, r1):
        beta = (i - size // 2) / scale
        iy = (i - size // 2) % size
        for j in range(c0, c1):
            alpha = (j - size // 2) / scale
            g2 = 1.0 - alpha * alpha - beta * beta
            if g2 <= 1e-12:
                continue
            g = math.sqrt(g2)
            v = spec[iy, (j - size // 2) % size]
            e = v.real * v.real + v.imag * v.imag
            if e == 0.0:
                continue
            s = cs - f * alpha / g
            t = ct + f * beta / g
            deposit(out, e, t, s, 0.5 * f * (1.0 - alpha * alpha) / (g2 * g * scale),
                    0.5 * f * (1.0 - beta * beta) / (g2 * g * scale))


def pixel_samples(spec, *, pitch, wavelength, resolution, focal_length_px, principal_point=None):
    """Spectrum energy falling on each pixel, from the unshifted spectrum ``spec`` (size, size).

    Parameters
    ----------
    spec : ndarray, shape (size, size)
        FFT of the pupil field; bin (iy, ix) of the centred spectrum is the frequency
        ((iy - M//2), (ix - M//2)) / (M p), i.e. direction cosines (alpha, beta) = lambda times
        that (Sect. 4.4.1).
    resolution, focal_length_px, principal_point
        The pixel grid (:func:`stages.holo.pose.pixel_direction_cosines`): a plane wave with
        direction cosines (alpha, beta) is imaged at x_n = -alpha / gamma, y_n = -beta / gamma,
        pixel (t, s) = (c_t - f y_n, c_s + f x_n) (Eq. 4.6).

    Returns
    -------
    ndarray, shape resolution
        The summed |spec|^2 of the bins whose directions fall on each pixel.

    Notes
    -----
    Each bin is mapped onto the image (Eq. 4.6) and its energy shared between the (at most two
    per axis) pixels its extent overlaps, the extent being one bin mapped with the local
    Jacobian of the direction-cosine -> pixel map. Every bin that lands in the image is counted
    exactly once, whatever the number of bins per pixel (>= 2, :func:`fft_size`) and however far
    off axis: a box of the on-axis pixel width read off-axis points up to 1.6 times (the cells
    shrink by ~cos^3 there) and, as whole taps shifted bilinearly, misweighed bins by up to
    +-7 % at non-integer widths. Directions beyond the sampled band do not reach the image.
    """
    size = spec.shape[0]
    h, w = resolution
    cs, ct = principal_point if principal_point is not None else ((w - 1) / 2, (h - 1) / 2)
    f = float(focal_length_px)
    scale = size * pitch / wavelength
    # Bins whose directions can reach the image: the direction cosines of the pixel edges.
    xn = (np.array([-0.5, w - 0.5]) - cs) / f
    yn = -(np.array([-0.5, h - 0.5]) - ct) / f
    x_lo, x_hi, y_lo, y_hi = xn.min(), xn.max(), yn.min(), yn.max()
    # |alpha| grows with |x_n| and falls with |y_n|: its extremes lie on the image's edges.
    ys = np.concatenate([[y_lo, y_hi], [0.0] if y_lo < 0 < y_hi else []])
    xs = np.concatenate([[x_lo, x_hi], [0.0] if x_lo < 0 < x_hi else []])
    xx, yy = np.meshgrid(xs, ys)
    norm = np.sqrt(xx ** 2 + yy ** 2 + 1)
    alpha, beta = -xx / norm, -yy / norm
    margin = 2
    r0 = int(np.clip(np.floor(beta.min() * scale) + size // 2 - margin, 0, size))
    r1 = int(np.clip(np.ceil(beta.max() * scale) + size // 2 + margin + 1, r0, size))
    c0 = int(np.clip(np.floor(alpha.min() * scale) + size // 2 - margin, 0, size))
    c1 = int(np.clip(np.ceil(alpha.max() * scale) + size // 2 + margin + 1, c0, size))
    # Two threads over halves of the bin rows, each into its own image (bins of both halves can
    # land on one pixel), summed.
    mid = (r0 + r1) // 2
    outs = [np.zeros((h, w), np.float64) for _ in range(2)]
    with ThreadPoolExecutor(2) as pool:
        list(pool.map(lambda job: _splat(spec, job[0], job[1], c0, c1, scale, float(cs), float(ct), f, job[2]),
                      [(r0, mid, outs[0]), (mid, r1, outs[1])]))
    return outs[0] + outs[1]


def form_image(field, pupil_quadrant, w2, *, pitch, wavelength, resolution, principal_point, focal_length_px,
               solid_angle, overwrite=False):
    """Intensity image (h, w) float32 of an aperture field (all steps of Sect. 4.4.1).

    ``pupil_quadrant`` and ``w2`` come from :func:`pupil` for the field's (n, n) grid; the pixel
    grid is ``resolution``, ``principal_point`` (c_s, c_t), ``focal_length_px``; ``solid_angle``
    is the solid angle per source in the image plane's normalised coordinates (1/f_px^2 of the
    light field that made the hologram). ``overwrite=True`` lets the field's buffer be reused
    (its content is then lost).
    """
    n = field.shape[0]
    size = fft_size(n, pitch=pitch, wavelength=wavelength, focal_length_px=focal_length_px)
    g = apply_pupil(field, pupil_quadrant, size=size, overwrite=overwrite)
    spec = scipy.fft.fft2(g, overwrite_x=True, workers=2)
    del g
    img = pixel_samples(spec, pitch=pitch, wavelength=wavelength, resolution=resolution,
                        focal_length_px=focal_length_px, principal_point=principal_point)
    return (img * (solid_angle * focal_length_px ** 2 / (float(size) ** 2 * max(w2, 1e-30)))).astype(np.float32)
