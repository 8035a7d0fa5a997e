"""Scalar diffraction between parallel planes (thesis Sect. 3.3.5–3.3.6, 5.2.2).

``propagate`` moves a sampled wavefield U(x, y, 0) to the plane z = distance:
the result is sampled on the same grid (same shape, pitch and centre),
shifted by ``offset``. Methods:

``"rs"``
    Exact first Rayleigh–Sommerfeld integral as a discrete convolution
    (thesis Eq. 3.21–3.23, Sect. 5.2.2): the sampled kernel is zero-padded to
    2N − 1 and multiplied in the DFT domain, so the result *is* the direct
    O(N⁴) sum, with padding independent of distance. Needs the kernel
    sampled at Nyquist (long distances; :func:`~stages.optics.sampling.check_rs`).
``"asm"``
    Angular spectrum (Eq. 3.13), band-limited (Matsushima & Shimobaba 2009,
    :func:`~stages.optics.sampling.asm_band_limit`), so distant propagation
    does not alias. Good at any distance; no offset.
``"fourier_shift"``
    Angular spectrum with the Fourier shift theorem for an offset target
    (Eq. 3.15–3.20), not band-limited: the padding must grow with distance,
    padding >= 1 + (|z| tanθ + |offset|)/(N p), sinθ = λ/(2p) (checked).
``"fresnel"``
    Paraxial (Fresnel) convolution by its analytic, separable transfer
    function, band-limited like ``asm``; for comparison and speed.

Both directions work: a negative distance propagates back towards −z.
FFT: ``scipy.fft`` on all cores (``workers=-1``); the padded FFT is pruned
(only the N non-zero rows are transformed first, only N rows transformed
back). Transfer functions are cached (:mod:`stages.optics.cache`).
"""

from __future__ import annotations

import numpy as np
import scipy.fft

from stages.optics import sampling
from stages.optics._validate import complex_dtype, finite, pair, pitch_pair, positive
from stages.optics.tilted import propagate_tilted, rotation_matrix  # noqa: F401  (public here too)
from stages.optics.transfer import transfer_function

METHODS = ("rs", "asm", "fourier_shift", "fresnel")


def propagate(field, *, pitch, wavelength, distance, method="rs", padding=2, offset=(0.0, 0.0),
              dtype=None, new_pitch=None, shape=None):
    """Propagate a wavefield to a parallel plane.

    Parameters
    ----------
    field : ndarray, shape (..., ny, nx), complex
        U(x, y, 0) sampled at (i - N//2)·pitch; leading axes are propagated
        independently (same wavelength).
    pitch : float or (py, px)
        Sample spacing in metres.
    wavelength : float
        Wavelength λ in metres.
    distance : float
        z of the target plane in metres (negative: back-propagation).
    method : {"rs", "asm", "fourier_shift", "fresnel"}
        See the module docstring.
    padding : float
        Padded FFT size / field size per axis (>= 2 for ``rs``).
    offset : (x0, y0)
        Centre of the target grid in metres (``rs`` and ``fourier_shift``).
    dtype : {None, complex64, complex128}
        Computation and output precision; default complex128 for double
        input, else complex64.
    new_pitch : float or (py, px), optional
        Sample the target at another pitch (Fig. 3.6: the source is
        resampled first, by Fourier interpolation or ideal low-pass).
    shape : (ny', nx'), optional
        Target samples (Fig. 3.6: the source is zero-padded to the larger
        size before propagating, the result cut to ``shape``).

    Returns
    -------
    ndarray, shape (..., ny', nx')
        U(x + x0, y + y0, distance) on the target grid.

    Raises
    ------
    ValueError
        Bad parameters; :class:`~stages.optics.sampling.SamplingError` when
        the grid cannot carry the propagation (message gives the smallest
        padding / largest pitch / shortest distance that works).

    Notes
    -----
    Time dependence e^{-iωt}, light towards +z. ``rs`` keeps the 1/(kr) term
    of the exact kernel ∂/∂z of e^{ikr}/r, which Eq. 3.21 drops (r ≫ λ);
    its transfer function is the DFT of the sampled kernel (so the result
    equals the sampled sum exactly), not the analytic transform that Sect.
    5.2.2 mentions (that one is ``asm``'s). Evanescent waves are dropped by
    ``asm``, ``fourier_shift`` and ``fresnel`` (they carry no energy away,
    Sect. 3.3.5, and cannot be back-propagated stably).

    References
    ----------
    F. Shen and A. Wang, "Fast-Fourier-transform based numerical integration
    method for the Rayleigh-Sommerfeld diffraction formula," Appl. Opt. 45,
    1102-1110 (2006), doi:10.1364/AO.45.001102
    """
    field = np.asarray(field)
    if field.ndim < 2:
        raise ValueError(f"field must have at least 2 axes (..., y, x); got shape {field.shape}")
    pitch = pitch_pair(pitch)
    wavelength = positive("wavelength", wavelength)
    distance = finite("distance", distance)
    if method not in METHODS:
        raise ValueError(f"method={method!r} is not one of {METHODS}")
    x0, y0 = pair("offset", offset)
    if (x0 or y0) and method not in ("rs", "fourier_shift"):
        raise ValueError(
            f"offset={offset!r} needs method 'rs' or 'fourier_shift' (method={method!r} "
            "propagates to the centred plane only)")
    dtype = complex_dtype(dtype, like=field.dtype)

    if new_pitch is not None:
        field = sampling.resample(field, pitch=pitch, new_pitch=new_pitch)
        pitch = pitch_pair(new_pitch)
    target = field.shape[-2:] if shape is None else tuple(int(n) for n in shape)
    work = tuple(max(a, b) for a, b in zip(field.shape[-2:], target))
    if work != field.shape[-2:]:
        field = sampling.crop_or_pad(field, work)

    out = _propagate_same_grid(field, pitch, wavelength, distance, method, padding, (x0, y0), dtype)
    if out.shape[-2:] != target:
        out = sampling.crop_or_pad(out, target)
    return out


def _propagate_same_grid(field, pitch, wavelength, distance, method, padding, offset, dtype):
    shape = field.shape[-2:]
    padded = sampling.padded_shape(shape, padding, method=method)
    if distance == 0.0 and offset == (0.0, 0.0):
        return field.astype(dtype, copy=True)
    if method == "rs":
        sampling.check_rs(shape, pitch, wavelength, distance, offset)
    elif method == "fourier_shift":
        sampling.check_fourier_shift(shape, padded, pitch, wavelength, distance, offset, padding)
    # The spectrum is kept transposed (x frequencies along rows: contiguous FFTs on both
    # passes), so ask for the transfer function of the transposed problem, which is H.T.
    x0, y0 = offset
    h = transfer_function(method, shape[::-1], padded[::-1], pitch[::-1], wavelength, distance,
                          (y0, x0), dtype)
    out = np.empty(field.shape, dtype)
    for index in np.ndindex(field.shape[:-2]):
        out[index] = apply_transfer(field[index], h, padded, dtype)
    return out


def apply_transfer(plane, h_t, padded, dtype):
    """ifft2(fft2(pad(plane)) · H) cropped to the plane's shape, with pruned, transposed FFTs.

    Parameters
    ----------
    plane : ndarray (ny, nx)
        Field, placed at the top-left corner of the (my, mx) zero-padded grid.
    h_t : ndarray (mx, my) or tuple (hx (mx,), hy (my,))
        The transfer function H in unshifted FFT order, *transposed* (x
        frequency along the first axis), or its separable factors.
    padded : (my, mx)
    dtype : complex dtype of the computation.

    Returns
    -------
    ndarray (ny, nx) of ``dtype``

    Notes
    -----
    Only the ny non-zero rows are transformed along x, and only ny rows are
    transformed back: 3/4 of the work of a full padded FFT pair. The spectrum
    lives transposed so that both passes run over contiguous lines.
    """
    ny, nx = plane.shape
    my, mx = padded
    w = scipy.fft.fft(np.asarray(plane, dtype=dtype), n=mx, axis=1, workers=-1)    # (ny, mx)
    wt = np.ascontiguousarray(w.T)                                                  # (mx, ny)
    del w
    spec = scipy.fft.fft(wt, n=my, axis=1, workers=-1)                              # (mx, my)
    del wt
    if isinstance(h_t, tuple):
        spec *= h_t[0][:, None]
        spec *= h_t[1][None, :]
    else:
        spec *= h_t
    spec = scipy.fft.ifft(spec, axis=1, overwrite_x=True, workers=-1)
    rows = np.ascontiguousarray(spec[:, :ny].T)                                     # (ny, mx)
    del spec
    rows = scipy.fft.ifft(rows, axis=1, overwrite_x=True, workers=-1)
    return rows[:, :nx]
