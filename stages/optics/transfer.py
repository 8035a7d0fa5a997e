"""Transfer functions of discrete propagation, built once and cached.

Each builder returns what multiplies the unshifted 2-D FFT of the padded
field (frequencies ``scipy.fft.fftfreq(m, pitch)``, zero frequency at index 0):

    X = fft2(pad(u)); u_z = crop(ifft2(X * H))

is the field ``u`` propagated by ``distance``. Every builder treats the two
axes alike, so the transfer function of the transposed problem (shape,
padding, pitch and offset swapped) is H.T: ``propagate`` asks for that, since it
keeps the spectrum transposed. All phases are computed in
float64 (the large k·z part reduced modulo 2π) and stored in the requested
complex dtype.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.fft

from stages.optics.cache import TRANSFER_CACHE
from stages.optics.sampling import asm_band_limit, fresnel_band_limit

TWO_PI = 2.0 * math.pi
#: Elements per float64 block while building (bounds the temporaries).
_BLOCK = 1 << 18


def transfer_function(method, shape, padded, pitch, wavelength, distance, offset, dtype):
    """The cached transfer function of ``method`` (see the module docstring).

    Parameters
    ----------
    method : {"rs", "asm", "fourier_shift", "fresnel"}
    shape, padded : (ny, nx), (my, mx)
        Field and FFT sizes.
    pitch : (py, px)
        Sample spacing in metres.
    wavelength, distance : float
        Metres; negative distance propagates back (towards −z).
    offset : (x0, y0)
        Lateral offset of the target grid in metres (rs, fourier_shift).
    dtype : numpy complex dtype

    Returns
    -------
    ndarray (my, mx) or tuple (hy (my,), hx (mx,))
        ``fresnel`` is separable and returns the two 1-D factors.
    """
    key = (method, tuple(shape), tuple(padded), tuple(float(p) for p in pitch), float(wavelength),
           float(distance), tuple(float(o) for o in offset), np.dtype(dtype).name)
    build = _BUILDERS[method]
    return TRANSFER_CACHE.get(
        key, lambda: build(tuple(shape), tuple(padded), pitch, wavelength, distance, offset,
                           np.dtype(dtype)))


def _axis(m, p, offset=0.0):
    """Unique |values| per axis and the index map back to all m bins (mirror symmetry)."""
    j = np.arange(m)
    if offset == 0.0:
        return np.minimum(j, m - j)[: m // 2 + 1], np.minimum(j, m - j)
    return j, None


def _assemble(values_y, map_y, values_x, map_x, block_fn, dtype):
    """Evaluate ``block_fn(vy, vx)`` on the outer grid of unique values, then mirror."""
    ny, nx = len(values_y), len(values_x)
    q = np.empty((ny, nx), dtype)
    rows = max(1, _BLOCK // max(nx, 1))
    for a in range(0, ny, rows):
        q[a:a + rows] = block_fn(values_y[a:a + rows, None], values_x[None, :])
    if map_y is not None:
        q = np.take(q, map_y, axis=0)
    if map_x is not None:
        q = np.take(q, map_x, axis=1)
    return q


def _unit_phasor(phase, dtype):
    out = np.empty(phase.shape, dtype)
    np.cos(phase, out=out.real, casting="same_kind")
    np.sin(phase, out=out.imag, casting="same_kind")
    return out


def _asm_like(shape, padded, pitch, wavelength, distance, limits, dtype):
    """exp(i2πz sqrt(1/λ² − f²)) inside |f_y| <= limits[0], |f_x| <= limits[1], 0 for evanescent."""
    (my, mx), (py, px) = padded, pitch
    iy, map_y = _axis(my, py)
    ix, map_x = _axis(mx, px)
    fy = iy / (my * py)
    fx = ix / (mx * px)
    inv_l = 1.0 / wavelength
    kz = math.fmod(TWO_PI * distance / wavelength, TWO_PI)
    fyl, fxl = limits

    def block(by, bx):
        fyb, fxb = fy[by], fx[bx]
        f2 = fyb * fyb + fxb * fxb
        root = np.sqrt(np.maximum(inv_l * inv_l - f2, 0.0))
        # 2πz(sqrt(1/λ² − f²) − 1/λ) without cancellation.
        phase = kz - TWO_PI * distance * f2 / (inv_l + root)
        h = _unit_phasor(phase, dtype)
        h[(f2 >= inv_l * inv_l) | (fyb > fyl) | (fxb > fxl)] = 0
        return h

    return _assemble(np.arange(len(iy)), map_y, np.arange(len(ix)), map_x, block, dtype)


def _build_asm(shape, padded, pitch, wavelength, distance, offset, dtype):
    limits = asm_band_limit(shape, padded, pitch, wavelength, distance)
    return _asm_like(shape, padded, pitch, wavelength, distance, limits, dtype)


def _build_fourier_shift(shape, padded, pitch, wavelength, distance, offset, dtype):
    h = _asm_like(shape, padded, pitch, wavelength, distance, (math.inf, math.inf), dtype)
    x0, y0 = offset
    (my, mx), (py, px) = padded, pitch
    if y0:
        h *= _unit_phasor(TWO_PI * scipy.fft.fftfreq(my, py) * y0, dtype)[:, None]
    if x0:
        h *= _unit_phasor(TWO_PI * scipy.fft.fftfreq(mx, px) * x0, dtype)[None, :]
    return h


def _build_fresnel(shape, padded, pitch, wavelength, distance, offset, dtype):
    fyl, fxl = fresnel_band_limit(shape, padded, pitch, wavelength, distance)
    kz = math.fmod(TWO_PI * distance / wavelength, TWO_PI)
    out = []
    for m, p, lim, phase0 in zip(padded, pitch, (fyl, fxl), (0.0, kz)):
        f = scipy.fft.fftfreq(m, p)
        h = _unit_phasor(phase0 - math.pi * wavelength * distance * f * f, dtype)
        h[np.abs(f) > lim] = 0
        out.append(h)
    return tuple(out)


def _build_rs(shape, padded, pitch, wavelength, distance, offset, dtype):
    """DFT of the sampled first Rayleigh–Sommerfeld kernel on the padded grid.

    K[d] = (z / (iλ)) p_y p_x e^{ikr}/r² (1 + i/(kr)),
    r = sqrt((d_y p_y + y0)² + (d_x p_x + x0)² + z²), d the cyclic sample lag.
    """
    (my, mx), (py, px) = padded, pitch
    x0, y0 = offset
    z = abs(distance)
    k = TWO_PI / wavelength
    kz = math.fmod(k * z, TWO_PI)
    iy, map_y = _axis(my, py, y0)
    ix, map_x = _axis(mx, px, x0)
    # Cyclic lag of bin j: j below m - m//2, else j - m (covers -(N-1)..N-1).
    lag_y = np.where(iy < my - my // 2, iy, iy - my) * py + y0
    lag_x = np.where(ix < mx - mx // 2, ix, ix - mx) * px + x0
    scale = z * py * px / wavelength

    def block(by, bx):
        dy, dx = lag_y[by], lag_x[bx]
        rho2 = dy * dy + dx * dx
        r2 = rho2 + z * z
        r = np.sqrt(r2)
        g = _unit_phasor(kz + k * rho2 / (r + z), np.complex128)
        g *= (scale / r2) * (1.0 / (k * r) - 1j)        # (1/i)(1 + i/(kr)) = 1/(kr) - i
        return g.astype(dtype, copy=False)

    kernel = _assemble(np.arange(len(iy)), map_y, np.arange(len(ix)), map_x, block, dtype)
    if distance < 0:
        # Back-propagation: the time-reversed (conjugate) kernel, whose transfer
        # function is the conjugate of the forward one for propagating waves.
        np.conjugate(kernel, out=kernel)
    return scipy.fft.fft2(kernel, overwrite_x=True, workers=-1)


_BUILDERS = {
    "rs": _build_rs,
    "asm": _build_asm,
    "fourier_shift": _build_fourier_shift,
    "fresnel": _build_fresnel,
}
