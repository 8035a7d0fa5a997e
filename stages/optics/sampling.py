"""Sampling of discrete propagation: padding, band limits, checks, resampling (thesis Sect. 3.3.6).

Every check raises a :class:`SamplingError` (a ``ValueError``) that names the
parameter, the value and the smallest padding / largest pitch that works.

Resampling (Fig. 3.6)
---------------------
A target plane may differ from the source plane in size or in pitch. The four
cases of Fig. 3.6 are: a bigger target — zero-pad in space; a smaller target —
cut in space; a finer pitch — zero-pad the (centred) spectrum; a coarser
pitch — cut the spectrum (an ideal low-pass, so nothing aliases).
:func:`resample` combines them; :func:`crop_or_pad` is the spatial half.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.fft

from stages.optics._validate import finite, pitch_pair, shape2


class SamplingError(ValueError):
    """A grid that cannot represent the requested propagation or resampling."""


def padded_shape(shape, padding, *, method="asm"):
    """FFT size for a field of ``shape`` zero-padded by the factor ``padding``.

    Parameters
    ----------
    shape : (ny, nx)
        Field samples.
    padding : float
        Padded size / field size per axis (>= 1).
    method : str
        For ``"rs"`` the linear convolution needs N − 1 zeros (thesis
        Sect. 3.3.6), so ``padding`` must reach (2N − 1)/N.

    Returns
    -------
    (my, mx) : tuple of int
        ``ceil(padding * N)`` rounded up to a fast FFT length.
    """
    ny, nx = shape2("shape", shape)
    padding = finite("padding", padding)
    if padding < 1:
        raise SamplingError(f"padding={padding!r} must be >= 1 (padded size / field size)")
    out = []
    for n in (ny, nx):
        m = math.ceil(padding * n - 1e-9)
        if method == "rs" and m < 2 * n - 1:
            raise SamplingError(
                f"padding={padding!r} is too small for method 'rs': the cyclic convolution "
                f"needs N - 1 = {n - 1} zeros, i.e. padding >= {(2 * n - 1) / n:.4f} (use padding=2)")
        out.append(scipy.fft.next_fast_len(m))
    return tuple(out)


def window_reach(n, m, pitch):
    """How far (m) light may move sideways before wrapping into the field window.

    A field of n samples zero-padded to m: light displaced by d lands on the
    window again (cyclically) only if |d| > (m - n)·pitch; the transfer
    function, sampled at 1/(m·pitch), is Nyquist-sampled while |d| <= m·pitch/2.
    Returns the smaller of the two.
    """
    return min(m * pitch / 2.0, (m - n) * pitch) if m > n else 0.0


def asm_band_limit(shape, padded, pitch, wavelength, distance):
    """Band limit (f_y, f_x) in 1/m of the band-limited angular spectrum method.

    Returns
    -------
    (fy_max, fx_max) : tuple of float
        Frequencies beyond which the transfer function is set to zero:
        f_max = 1 / (λ sqrt(1 + (z / d)²)), d = :func:`window_reach`.

    Notes
    -----
    The transfer function H = exp(i2πz sqrt(1/λ² − f²)) moves the plane wave
    of frequency f sideways by z·f/sqrt(1/λ² − f²). Keeping only the
    frequencies that move at most d both samples H at Nyquist and stops light
    from wrapping around the padded window. With padding 2, d = m·p/2 and this
    is exactly the band limit of Matsushima & Shimobaba (2009),
    f_max = 1/(λ sqrt((2Δf z)² + 1)) with Δf = 1/(m p).

    References
    ----------
    K. Matsushima and T. Shimobaba, "Band-limited angular spectrum method for
    numerical simulation of free-space propagation in far and near fields,"
    Opt. Express 17, 19662-19673 (2009), doi:10.1364/OE.17.019662
    """
    py, px = pitch_pair(pitch)
    out = []
    for n, m, p in zip(shape, padded, (py, px)):
        d = window_reach(n, m, p)
        if distance == 0:
            out.append(1.0 / wavelength)
        elif d == 0:
            out.append(0.0)
        else:
            out.append(1.0 / (wavelength * math.sqrt(1.0 + (distance / d) ** 2)))
    return tuple(out)


def fresnel_band_limit(shape, padded, pitch, wavelength, distance):
    """Band limit (f_y, f_x) in 1/m for the Fresnel transfer function.

    exp(−iπλz f²) moves frequency f by λ z f sideways; keeping λ|z|f <= d
    (:func:`window_reach`) avoids aliasing and wrap-around, as for the ASM.
    """
    py, px = pitch_pair(pitch)
    out = []
    for n, m, p in zip(shape, padded, (py, px)):
        d = window_reach(n, m, p)
        out.append(math.inf if distance == 0 else d / (wavelength * abs(distance)))
    return tuple(out)


def check_fourier_shift(shape, padded, pitch, wavelength, distance, offset, padding):
    """Raise :class:`SamplingError` if Fourier-shift propagation would wrap around.

    The unlimited spectrum (|f| <= 1/(2p)) moves light up to
    |z|·tanθ + |x0| sideways, sinθ = λ/(2p); it must not wrap into the field
    window, so the padded width must be at least N·p + |z| tanθ + |x0| per
    axis (thesis Fig. 3.5: the padding grows with the distance).
    """
    py, px = pitch_pair(pitch)
    x0, y0 = offset
    needed = []
    for n, m, p, o, axis in zip(shape, padded, (py, px), (y0, x0), ("y", "x")):
        s = wavelength / (2.0 * p)
        if s >= 1.0:
            raise SamplingError(
                f"pitch={p!r} m <= wavelength/2: the grid carries grazing waves that move "
                f"arbitrarily far, so method 'fourier_shift' cannot be padded enough; "
                f"use method='asm' (band-limited) or 'rs'")
        reach = abs(distance) * s / math.sqrt(1.0 - s * s) + abs(o)
        if (m - n) * p < reach - 1e-12 * reach:
            needed.append(1.0 + reach / (n * p))
    if needed:
        need = math.ceil(max(needed) * 100) / 100
        raise SamplingError(
            f"padding={padding!r} is too small for method 'fourier_shift' at distance={distance!r} m, "
            f"offset={tuple(offset)!r} m: light moves up to {max(needed) - 1:.3g} field widths "
            f"sideways and wraps around; use padding >= {need:.2f}, or method='rs' "
            f"(padding 2 at any distance)")


def check_rs(shape, pitch, wavelength, distance, offset):
    """Raise :class:`SamplingError` if the Rayleigh–Sommerfeld kernel is undersampled.

    The kernel e^{ikr}/r² has local frequency ρ/(λr) at lateral offset ρ; it
    must stay below Nyquist 1/(2p) out to half the field width plus the
    offset, ρ = N·p/2 + |x0| (the critical-sampling criterion of Voelz &
    Roggemann for the impulse-response method, here for the exact kernel).
    Closer than that, use the band-limited ``asm``.

    References
    ----------
    D. G. Voelz and M. C. Roggemann, "Digital simulation of scalar optical
    diffraction: revisiting chirp function sampling criteria and consequences,"
    Appl. Opt. 48, 6132-6142 (2009), doi:10.1364/AO.48.006132
    """
    py, px = pitch_pair(pitch)
    x0, y0 = offset
    for n, p, o in zip(shape, (py, px), (y0, x0)):
        rho = n * p / 2.0 + abs(o)
        nu = rho / (wavelength * math.hypot(rho, distance))
        if nu > 1.0 / (2.0 * p) * (1 + 1e-12):
            q = 4.0 * p * p / (wavelength * wavelength) - 1.0
            z_min = rho * math.sqrt(q) if q > 0 else math.inf
            p_max = wavelength * math.hypot(rho, distance) / (2.0 * rho)
            raise SamplingError(
                f"distance={distance!r} m is too short for method 'rs' at pitch={p!r} m: the kernel "
                f"is undersampled (local frequency {nu:.4g} 1/m > Nyquist {1 / (2 * p):.4g} 1/m at "
                f"offset {rho:.4g} m); use |distance| >= {z_min:.4g} m, or pitch <= {p_max:.4g} m, "
                f"or method='asm' (band-limited)")


def crop_or_pad(field, shape):
    """Cut or zero-pad the last two axes to ``shape``, keeping the centre sample N//2.

    Fig. 3.6, spatial cases: the sample at the origin stays at the origin, so a
    pad followed by a crop returns the input exactly.
    """
    field = np.asarray(field)
    ny, nx = shape2("shape", shape)
    out = np.zeros(field.shape[:-2] + (ny, nx), dtype=field.dtype)
    src, dst = [], []
    for n_in, n_out in zip(field.shape[-2:], (ny, nx)):
        lo = n_in // 2 - n_out // 2        # index in the input of output sample 0
        a = max(lo, 0)
        b = min(lo + n_out, n_in)
        src.append(slice(a, b))
        dst.append(slice(a - lo, b - lo))
    out[(..., *dst)] = field[(..., *src)]
    return out


def _fft_size_for_ratio(n, ratio, limit=8):
    """Smallest m >= n with m·ratio (nearly) an integer, for Fourier resampling."""
    for m in range(n, limit * n + 1):
        mm = m * ratio
        if abs(mm - round(mm)) < 1e-6 * max(1.0, mm) and round(mm) >= 1:
            return m, int(round(mm))
    return None


def resample(field, *, pitch, new_pitch=None, shape=None):
    """Resample a field to another pitch and/or size (thesis Fig. 3.6).

    Parameters
    ----------
    field : ndarray, shape (..., ny, nx), complex
        Field sampled at ``pitch`` metres, centre sample N//2 at the origin.
    pitch : float or (py, px)
        Input sample spacing in metres.
    new_pitch : float or (py, px), optional
        Output sample spacing in metres (default: ``pitch``).
    shape : (ny', nx'), optional
        Output samples (default: the same physical extent at ``new_pitch``).

    Returns
    -------
    ndarray, shape (..., ny', nx')
        The band-limited (trigonometric) interpolation of ``field`` on the
        grid (i - N'//2)·new_pitch: exact for a field band-limited to the
        smaller of the two Nyquist bands and contained in the window.

    Notes
    -----
    Size changes cut or zero-pad in space; pitch changes zero-pad or cut the
    centred spectrum of a window W = m·p = m'·p' (m, m' integers, found by
    search; an incommensurable pitch ratio raises). Cutting the spectrum is an
    ideal low-pass, so a coarser pitch does not alias.
    """
    field = np.asarray(field)
    p_in = pitch_pair(pitch)
    p_out = p_in if new_pitch is None else pitch_pair(new_pitch)
    n_in = field.shape[-2:]
    if shape is None:
        shape = tuple(max(1, int(round(n * a / b))) for n, a, b in zip(n_in, p_in, p_out))
    n_out = shape2("shape", shape)
    if all(math.isclose(a, b, rel_tol=1e-12) for a, b in zip(p_in, p_out)):
        return crop_or_pad(field, n_out)
    sizes = []
    for n, a, b in zip(n_in, p_in, p_out):
        found = _fft_size_for_ratio(n, a / b)
        if found is None:
            raise SamplingError(
                f"new_pitch={b!r} m: the ratio pitch/new_pitch = {a / b:.8g} is not a ratio of "
                f"integers up to {8 * n}; choose new_pitch = pitch * m / m' for integers m, m'")
        sizes.append(found)
    (my, my2), (mx, mx2) = sizes
    ax = (-2, -1)
    # Origin to index 0 for the FFT, back to N//2 after: ifftshift moves N//2 to 0.
    work = scipy.fft.ifftshift(crop_or_pad(field, (my, mx)), axes=ax)
    spec = scipy.fft.fftshift(scipy.fft.fft2(work, axes=ax, workers=-1), axes=ax)
    spec = scipy.fft.ifftshift(crop_or_pad(spec, (my2, mx2)), axes=ax)
    out = scipy.fft.fftshift(scipy.fft.ifft2(spec, axes=ax, workers=-1), axes=ax)
    out *= (my2 * mx2) / (my * mx)
    out = out.astype(np.result_type(field.dtype, np.complex64), copy=False)
    return crop_or_pad(out, n_out)

