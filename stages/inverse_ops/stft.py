"""Local spectra of a hologram (thesis Eq. 6.5-6.7) and the views made from them.

An aperture of n x n samples centred on a camera position is multiplied by a
thin-lens function (Eq. 6.7) and an apodization window (Sect. 4.4.1), then
Fourier transformed: the short-term Fourier transform of Sect. 6.6.1. Bin
(l, m) of the centred spectrum is the plane wave of direction cosines

    alpha = lambda (m - n/2) / (n p),   beta = lambda (l - n/2) / (n p)

(row l runs along +y like the hologram's rows). Views are made from the
intensity of that spectrum (:mod:`stages.inverse_ops.views`): by sharing each
bin's energy among the pixels its direction falls in
(:mod:`stages.inverse_ops.mapping`) or, with fewer than 1.5 bins per pixel, by
reading it at each pixel's direction cosines
(:func:`stages.inverse_ops.geometry.pixel_directions`, Eq. 4.6).
"""

from __future__ import annotations

import functools
import math

import cv2
import numpy as np
import scipy.fft

from stages.optics.camera import thin_lens

APODIZATIONS = ("cosine", "hann", "none")


def window(n, kind="cosine"):
    """1-D apodization window over n samples, taken at sample centres x = (i - n/2 + 1/2) / n.

    Parameters
    ----------
    n : int
        Number of samples.
    kind : {"cosine", "hann", "none"}
        ``"cosine"``: cos(pi x), 1 in the middle, falling towards 0 at the
        aperture's edges x = +-1/2, which lie half a sample beyond the end
        samples, so no sample is zero and the window is symmetric about the
        aperture centre (thesis Sect. 4.4.1); ``"hann"``: its square;
        ``"none"``: the bare rectangular aperture.

    Notes
    -----
    Not :func:`stages.optics.camera.apodization`: that one is 2-D, float32,
    sampled at (i - n//2) p (its first sample is 0, and it has no "none").
    """
    x = (np.arange(n) - n / 2 + 0.5) / n
    if kind == "cosine":
        return np.cos(np.pi * x)
    if kind == "hann":
        return np.cos(np.pi * x) ** 2
    if kind == "none":
        return np.ones(n)
    raise ValueError(f"apodization={kind!r} must be one of {APODIZATIONS}")


def aperture_kernel(n, *, pitch, wavelength, focal_length, apodization="cosine"):
    """Lens x window x (-1)^(l+m), complex64 (n, n): one multiply before a plain FFT.

    The lens is :func:`stages.optics.camera.thin_lens` (Eq. 4.8/6.7) on the
    samples ((l - n/2) p, (m - n/2) p), built in complex128;
    ``focal_length <= 0`` or ``inf`` means no lens. With the checkerboard
    folded in, ``fft2(block * kernel)`` has the centred spectrum's bin
    (l, m) at raw index (l, m), up to the factor
    (-1)^(l+m) (n even), which :func:`local_spectrum` removes when the phase
    is wanted.
    """
    if n % 2:
        raise ValueError(f"aperture of {n} samples must be even")
    w = window(n, apodization)
    sign = 1.0 - 2.0 * (np.arange(n) % 2)
    w2d = (w * sign)[:, None] * (w * sign)[None, :]
    if not (0 < focal_length < math.inf):
        return w2d.astype(np.complex64)
    lens = thin_lens((n, n), pitch=pitch, wavelength=wavelength, focal_length=focal_length, dtype=np.complex128)
    return (lens * w2d).astype(np.complex64)


def aperture_origin(centre, n, *, pitch, shape):
    """First sample (row, col) of the n x n aperture nearest ``centre`` and its true centre.

    Returns ``(r0, c0), (x, y)``: the aperture covers rows r0..r0+n-1 (which
    may run past the hologram) and its sample n/2 sits at (x, y) metres.
    """
    ny, nx = shape
    c0 = int(round(centre[0] / pitch + nx / 2 - n / 2))
    r0 = int(round(centre[1] / pitch + ny / 2 - n / 2))
    return (r0, c0), ((c0 + n / 2 - nx / 2) * pitch, (r0 + n / 2 - ny / 2) * pitch)


def cut_aperture(field, origin, n, *, row_offset=0):
    """The n x n block of ``field`` at ``origin``, zero outside the hologram.

    ``field`` may be a slab of rows of the full hologram starting at full-hologram
    row ``row_offset``; ``origin`` is in full-hologram indices.
    Returns the block and the (rows, cols) slices of it that lie inside.
    """
    r0, c0 = origin[0] - row_offset, origin[1]
    ny, nx = field.shape[-2:]
    block = np.zeros(field.shape[:-2] + (n, n), dtype=np.complex64)
    rs, re = max(r0, 0), min(r0 + n, ny)
    cs, ce = max(c0, 0), min(c0 + n, nx)
    inside = (slice(rs - r0, re - r0), slice(cs - c0, ce - c0))
    if rs < re and cs < ce:
        block[..., inside[0], inside[1]] = field[..., rs:re, cs:ce]
    return block, inside


def window_energy(n, inside, apodization):
    """Sum of w^2 over the part ``inside`` of an n x n aperture."""
    w2 = window(n, apodization) ** 2
    return float(w2[inside[0]].sum() * w2[inside[1]].sum())


def local_spectrum(block, kernel, *, workers=None):
    """Centred local spectrum S(l, m) of aperture blocks (..., n, n) (Eq. 6.5-6.6).

    ``kernel`` from :func:`aperture_kernel`. S is the DFT with sample and
    frequency origins at index n/2: S(l, m) = sum U w L exp(-2 pi i
    ((l-n/2)(j-n/2) + (m-n/2)(i-n/2)) / n).
    """
    n = block.shape[-1]
    spec = scipy.fft.fft2(block * kernel, workers=workers)
    sign = 1.0 - 2.0 * (np.arange(n) % 2)
    return spec * (sign[:, None] * sign[None, :]).astype(np.float32)


def spectral_intensity(block, kernel, *, workers=None):
    """|S|^2 of aperture blocks (..., n, n), float32 (no sign fix needed); ``block`` is overwritten."""
    block = np.multiply(block, kernel, out=block) if block.dtype == np.complex64 else block * kernel
    spec = scipy.fft.fft2(block, workers=workers, overwrite_x=True)
    return np.square(spec.real) + np.square(spec.imag)


def bin_coordinates(alpha, beta, *, n, pitch, wavelength):
    """Fractional spectrum indices (col, row) = n/2 + (alpha, beta) n p / lambda, float32."""
    scale = n * pitch / wavelength
    return ((n / 2 + alpha * scale).astype(np.float32), (n / 2 + beta * scale).astype(np.float32))


def sample_intensity(intensity, map_x, map_y, *, bins_per_pixel=1.0):
    """Bilinear samples of a spectrum's intensity at fractional bins.

    Where one pixel spans several bins (``bins_per_pixel`` q > 1.5), the intensity is first
    low-pass filtered over about one pixel: the thesis's low-pass before down-sampling that
    removes the finer speckle of a large aperture (Sect. 6.3.2 "Speckle elimination",
    4.4.5), here a centred triangle of half-width q bins (weights 1 - |m|/q), which also
    keeps each pixel centred on its own direction.
    """
    if bins_per_pixel > 1.5:
        r = int(np.floor(bins_per_pixel))
        taps = 1.0 - np.abs(np.arange(-r, r + 1)) / bins_per_pixel
        taps = (taps / taps.sum()).astype(np.float32)
        intensity = cv2.sepFilter2D(intensity, -1, taps, taps, borderType=cv2.BORDER_CONSTANT)
    return cv2.remap(intensity, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)


def sample_complex(spectrum, map_x, map_y):
    """Bilinear samples of a complex spectrum at fractional bins (complex64)."""
    re = cv2.remap(np.ascontiguousarray(spectrum.real, dtype=np.float32), map_x, map_y, cv2.INTER_LINEAR,
                   borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    im = cv2.remap(np.ascontiguousarray(spectrum.imag, dtype=np.float32), map_x, map_y, cv2.INTER_LINEAR,
                   borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    return (re + 1j * im).astype(np.complex64)


@functools.lru_cache(maxsize=64)
def edge_coverage(n, bins_per_pixel, pixels, apodization="cosine"):
    """Fraction of a full neighbourhood's light that reaches each pixel of a row of ``pixels`` (1-D).

    With one source per pixel and none beyond the image (the forward mapping of Sect. 6.3.2),
    pixels near the border lose the light their neighbours beyond the border would have
    spread into them through the window's point-spread function (taken over one period
    of its DTFT, |bin offset| <= n/2). Returns, per pixel, the
    expected intensity of a uniform unit field of sources at the image's pixels divided by
    that of an unbounded one, through the same |DTFT(window)|^2, box filter and sampling as
    :func:`sample_intensity`; 1 in the interior. Cached (the result is read-only).
    """
    q = float(bins_per_pixel)
    over = 16                                                               # table: 1/16 bin steps
    psf = np.abs(np.fft.fft(window(n, apodization), n * over)) ** 2         # |DTFT(window)|^2, period n

    def expected(first, last):
        src = n / 2 + q * (np.arange(first, last) - pixels // 2)          # source bins
        x = np.arange(n)[:, None] - src[None, :]                            # bin - source
        table = np.interp(np.mod(x, n) * over, np.arange(n * over + 1), np.append(psf, psf[0]))
        e = np.where(np.abs(x) <= n / 2, table, 0.0).sum(axis=1).astype(np.float32)
        at = (n / 2 + q * (np.arange(pixels) - pixels // 2)).astype(np.float32)
        row = np.repeat(e[None, :], 3, axis=0)
        return sample_intensity(row, at[None, :], np.ones((1, pixels), np.float32), bins_per_pixel=q)[0]

    reach = int(np.ceil(n / q)) + 2                                         # one period of the DTFT
    full = expected(-reach, pixels + reach)
    inside = expected(0, pixels)
    # A pixel no bin reaches (a view narrower than the window's reach) gets no correction, and
    # none is ever zero (the views divide by it).
    out = np.divide(inside, full, out=np.ones_like(full), where=(full > 0) & (inside > 0))
    out.setflags(write=False)
    return out


def radiometric_gain(distance, *, n, pitch, wavelength, focal_length_px, focus_distance, energy,
                     amplitude="thesis"):
    """Factor turning |S|^2 into the intensity I of the sources, per pixel.

    Parameters
    ----------
    distance : ndarray (h, w)
        Camera-to-focus-plane distance R of each pixel, metres.
    energy : float
        Sum of w^2 over the aperture samples inside the hologram.
    amplitude : {"thesis", "unit"}
        How the sources were written: ``"thesis"``, A0 = sqrt(I) so the field
        is sqrt(I) e^{ikr}/r (Sect. 4.4.2); ``"unit"``, A0 = sqrt(I) r so the
        field's modulus at the hologram is sqrt(I).

    Notes
    -----
    One source per pixel with independent phases (the forward mapping of
    Sect. 6.3.2) gives E|S|^2 = (I/R^2) n^2 sum(w^2) / J, where J is the
    number of spectrum bins per pixel (Parseval). For the sheared light-field
    camera J = (n p Z_f^2 / (lambda f_px R^2))^2 exactly (the Jacobian of
    the map pixel -> direction cosines is Z_f^2 / (f_px^2 R^4)).
    """
    jac = (n * pitch * focus_distance ** 2 / (wavelength * focal_length_px * distance ** 2)) ** 2
    gain = jac / (n * n * max(energy, 1e-30))
    if amplitude == "thesis":
        gain = gain * distance ** 2
    elif amplitude != "unit":
        raise ValueError(f"amplitude={amplitude!r} must be 'thesis' or 'unit'")
    return gain.astype(np.float32)
