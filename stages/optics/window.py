"""Propagation of a window of a large plane (thesis Sect. 3.3.5-3.3.6, Fig. 3.6).

A camera aperture (or any small target) in front of a large hologram sees only the part of it
from which light reaches the target within the directions that matter. ``propagate_window``
reads just that region through a ``read(rows, cols)`` callback (so the source may be a
memory-mapped or chunked array), propagates it with the band-limited angular spectrum of
:func:`~stages.optics.propagate.propagate` (the same cached transfer function and pruned,
transposed FFTs), applies the sub-sample part of the target's lateral position as a Fourier
shift (Eq. 3.15-3.20) and returns the target window.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.fft

from stages.optics._validate import finite, pair, positive, shape2
from stages.optics.sampling import padded_shape
from stages.optics.transfer import transfer_function


def read_window(read, shape, *, pitch, center, size):
    """The (size, size) window of a plane centred, to the nearest sample, on ``center``.

    Parameters
    ----------
    read : callable
        ``read(rows, cols)`` returns the source samples for two slices clipped to ``shape``.
    shape : (ny, nx)
        Samples of the source plane; sample (i, j) sits at ((j - nx/2) p, (i - ny/2) p).
    pitch : float
        Sample spacing p in metres.
    center : (x, y)
        Requested window centre in metres.
    size : int
        Window samples per side.

    Returns
    -------
    window : ndarray (size, size) complex64
        Source samples, zero outside the source plane; window sample size/2 (integer division
        for odd sizes: ``size // 2`` is taken as size/2 rounded down) is the sample nearest
        to ``center``.
    origin : (x0, y0)
        Position in metres of window sample (size/2, size/2): ``center`` to within p/2.
    """
    ny, nx = shape2("shape", shape)
    cx, cy = pair("center", center)
    i0 = int(round(cy / pitch + ny / 2 - size / 2))
    j0 = int(round(cx / pitch + nx / 2 - size / 2))
    origin = ((j0 + size / 2 - nx / 2) * pitch, (i0 + size / 2 - ny / 2) * pitch)
    r0, r1 = max(i0, 0), min(i0 + size, ny)
    c0, c1 = max(j0, 0), min(j0 + size, nx)
    if (r0, r1, c0, c1) == (i0, i0 + size, j0, j0 + size):
        return np.asarray(read(slice(r0, r1), slice(c0, c1)), np.complex64), origin
    out = np.zeros((size, size), np.complex64)
    if r1 > r0 and c1 > c0:
        out[r0 - i0:r1 - i0, c0 - j0:c1 - j0] = read(slice(r0, r1), slice(c0, c1))
    return out, origin


def propagate_window(read, shape, *, pitch, wavelength, distance, center, size, reach=0.0):
    """Field on a (size, size) window of the parallel plane at ``distance``, centred on ``center``.

    Parameters
    ----------
    read : callable
        ``read(rows, cols)`` returns samples of the source plane (see :func:`read_window`).
    shape : (ny, nx)
        Samples of the source plane z = 0.
    pitch : float
        Sample spacing in metres (source and target).
    wavelength : float
        λ in metres.
    distance : float
        z >= 0 of the target plane in metres.
    center : (x, y)
        Centre of the target window in metres.
    size : int
        Target samples per side (even).
    reach : float, default 0
        Lateral distance in metres from which light that matters reaches the window, e.g.
        z·tanθ for light travelling at most θ off axis. The source region read is the window
        widened by ``reach`` on each side, but never wider than the source plane seen from
        ``center``.

    Returns
    -------
    ndarray (size, size) complex64
        U(x + center_x, y + center_y, distance) at x, y = (i - size/2)·pitch, i.e. target sample
        size/2 sits at ``center``. At distance 0 the window is read as is, centred on the
        sample nearest to ``center`` (no sub-sample shift).

    Notes
    -----
    The region read (m samples per side) is zero-padded to next_fast_len(2m) and propagated
    by the band-limited angular spectrum (thesis Eq. 3.13; Matsushima & Shimobaba 2009,
    doi:10.1364/OE.17.019662), so light leaving the region within the band limit does not wrap
    around. The window origin lies on the source's sample grid; the remaining shift
    (|s| <= p/2 per axis) multiplies the spectrum by e^{2πi f·s} (Fourier shift theorem,
    Eq. 3.15).
    """
    ny, nx = shape2("shape", shape)
    pitch = positive("pitch", pitch)
    wavelength = positive("wavelength", wavelength)
    distance = finite("distance", distance)
    if distance < 0:
        raise ValueError(f"distance={distance!r} must be >= 0 (the target lies in front of the source)")
    if distance == 0:
        return read_window(read, shape, pitch=pitch, center=center, size=size)[0]
    cx, cy = pair("center", center)
    extra = int(math.ceil(finite("reach", reach) / pitch - 1e-9))
    ci, cj = cy / pitch + ny / 2, cx / pitch + nx / 2
    edge = max(ci, ny - ci, cj, nx - cj)
    half = max(size / 2, min(size / 2 + extra, edge))
    m = int(math.ceil(half)) * 2
    window, (wx0, wy0) = read_window(read, shape, pitch=pitch, center=center, size=m)
    padded = padded_shape((m, m), 2)
    h = transfer_function("asm", (m, m), padded, (pitch, pitch), wavelength, distance, (0.0, 0.0),
                          np.dtype(np.complex64))
    f = scipy.fft.fftfreq(padded[0], pitch)
    out = _apply_shifted(window, h, padded, (cx - wx0, cy - wy0), f)
    c = (m - size) // 2
    return np.ascontiguousarray(out[c:c + size, c:c + size])


def _apply_shifted(window, h, padded, shift, f):
    """crop(ifft2(fft2(pad(window)) · H · e^{2πi f·shift})), the padding pruned from the FFTs.

    Only the window's rows are transformed along x and only its rows transformed back (3/4 of
    a padded FFT pair), without transposing the spectrum: on 2 cores a (4096 -> 8192)^2 pair
    runs ~1.8x faster than :func:`~stages.optics.propagate.apply_transfer`, whose two
    transposes of the padded spectrum cost as much as its FFTs.
    """
    m, n = window.shape
    sx, sy = shift
    spec = scipy.fft.fft(window, n=padded[1], axis=1, workers=-1)                   # (m, Mx)
    if sx:
        spec *= np.exp(2j * np.pi * f * sx).astype(np.complex64)[None, :]
    spec = scipy.fft.fft(spec, n=padded[0], axis=0, overwrite_x=True, workers=-1)  # (My, Mx)
    spec *= h
    if sy:
        spec *= np.exp(2j * np.pi * f * sy).astype(np.complex64)[:, None]
    spec = scipy.fft.ifft(spec, axis=0, overwrite_x=True, workers=-1)[:m]
    return scipy.fft.ifft(spec, axis=1, overwrite_x=True, workers=-1)[:, :n]
