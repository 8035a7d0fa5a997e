"""Image formation of the wave camera (thesis Sect. 4.2 step 4, Sect. 4.4.1).

U(P') on the aperture -> aperture mask and cosine apodization -> thin lens
L = exp(-i k sqrt(x^2 + y^2 + f^2)) (Eq. 4.8, image plane at infinity) -> FFT (plane-wave
decomposition) -> intensities at the direction cosines of the pixels (Eq. 4.6, bilinear).
The lens, mask and window are those of :mod:`stages.optics.camera`.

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
from concurrent.futures import ThreadPoolExecutor
from functools import partial

import numba
import numpy as np
import scipy.fft
from scipy.ndimage import map_coordinates, uniform_filter1d

from stages.optics.cache import TransferCache
from stages.optics.camera import aperture_mask, apodization as cosine_window, thin_lens

APERTURE_SHAPES = ("circular", "rectangular")
APODIZATIONS = ("cosine", "none")
#: Pupils of recent cameras (the views of one workflow share lens and aperture): 128 MiB holds
#: three wavelengths of a 4096-sample aperture.
PUPIL_CACHE = TransferCache(max_bytes=128 * 2**20)
#: Widest pixel box (spectrum bins) integrated per pixel; wider boxes filter the whole spectrum.
_MAX_PIXEL_TAPS = 5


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


def box_kernel(width):
    """1-D box of (fractional) ``width`` samples, centred, partial end weights, sum 1.

    Boxes wider than 3 samples use the nearest odd integer width.
    """
    if width <= 1:
        return np.ones(1)
    if width > 3:
        size = 2 * int(round((width - 1) / 2)) + 1
        return np.full(size, 1.0 / size)
    half = int(math.ceil(width / 2 - 0.5))
    i = np.arange(-half, half + 1)
    weights = np.clip(np.minimum(i + 0.5, width / 2) - np.maximum(i - 0.5, -width / 2), 0, None)
    return weights / weights.sum()


@numba.njit(inline="always")
def _tap(box, a, frac, index, size, shift):
    """Weight of tap ``a`` of a box convolved with the bilinear pair (1 - frac, frac); the shifted
    spectrum index of bin ``index`` (-1 outside the spectrum)."""
    nb = box.size
    w = ((1 - frac) * box[a] if a < nb else 0.0) + (frac * box[a - 1] if a > 0 else 0.0)
    if index < 0 or index >= size:
        return w, -1
    index += shift
    return w, index - size if index >= size else index


@numba.njit(parallel=True, cache=True)
def _sample_boxed(spec, shift, rows, cols, box, out):
    # out[p] = bilinear sample at (rows[p], cols[p]) of B * |S|^2, S[k] = spec[(k + shift) % size],
    # B the separable box, zero outside the spectrum (and 0 for samples outside it). Box and
    # bilinear weights combine into one separable kernel of box.size + 1 taps per axis.
    size = spec.shape[0]
    hb = box.size // 2
    for p in numba.prange(rows.size):
        r, c = rows[p], cols[p]
        if not (r >= 0 and r <= size - 1 and c >= 0 and c <= size - 1):
            out[p] = 0
            continue
        r0, c0 = int(math.floor(r)), int(math.floor(c))
        acc = 0.0
        for a in range(box.size + 1):
            wa, ys = _tap(box, a, r - r0, r0 - hb + a, size, shift)
            if ys < 0:
                continue
            t = 0.0
            for b in range(box.size + 1):
                wb, xs = _tap(box, b, c - c0, c0 - hb + b, size, shift)
                if xs >= 0:
                    v = spec[ys, xs]
                    t += wb * (v.real * v.real + v.imag * v.imag)
            acc += wa * t
        out[p] = acc


def pixel_samples(spec, *, pitch, wavelength, alpha, beta, width):
    """Pixel values from the unshifted spectrum ``spec`` (size, size) of the pupil field.

    The spectrum intensity |spec|^2 is averaged over a pixel's footprint (a separable box of
    ``width`` bins, :func:`box_kernel`) and sampled bilinearly at the direction cosines
    (alpha, beta) of the pixels: bin (iy, ix) of the centred spectrum is the frequency
    ((iy - M//2), (ix - M//2)) / (M p), i.e. direction cosine lambda times that (Sect. 4.4.1).
    Pixel values are then integrals over the pixel (Eq. 4.6's "weighted sum of the directional
    cosines") rather than point samples, which would over-read narrow spots at pixel centres.
    """
    size = spec.shape[0]
    scale = size * pitch / wavelength
    rows = np.ascontiguousarray((beta * scale + size // 2).ravel())
    cols = np.ascontiguousarray((alpha * scale + size // 2).ravel())
    box = box_kernel(width)
    out = np.empty(rows.size, np.float64)
    if box.size <= _MAX_PIXEL_TAPS:
        _sample_boxed(spec, size - size // 2, rows, cols, box, out)
    else:
        # Wide boxes: a running mean over the whole centred intensity (O(1) per bin).
        inten = scipy.fft.fftshift(spec.real ** 2 + spec.imag ** 2)
        for axis in (0, 1):
            inten = uniform_filter1d(inten, box.size, axis=axis, mode="constant")
        out = map_coordinates(inten, np.stack([rows, cols]), order=1, mode="constant")
    return out.reshape(alpha.shape)


def form_image(field, pupil_quadrant, w2, *, pitch, wavelength, alpha, beta, focal_length_px, solid_angle,
               overwrite=False):
    """Intensity image (h, w) float32 of an aperture field (all steps of Sect. 4.4.1).

    ``pupil_quadrant`` and ``w2`` come from :func:`pupil` for the field's (n, n) grid;
    ``overwrite=True`` lets the field's buffer be reused (its content is then lost).
    """
    n = field.shape[0]
    size = fft_size(n, pitch=pitch, wavelength=wavelength, focal_length_px=focal_length_px)
    g = apply_pupil(field, pupil_quadrant, size=size, overwrite=overwrite)
    spec = scipy.fft.fft2(g, overwrite_x=True, workers=2)
    del g
    img = pixel_samples(spec, pitch=pitch, wavelength=wavelength, alpha=alpha, beta=beta,
                        width=size * pitch / (wavelength * focal_length_px))
    return (img * (solid_angle * pitch ** 2 / (wavelength ** 2 * max(w2, 1e-30)))).astype(np.float32)
