"""Propagation to a tilted plane by rotating the angular spectrum (thesis Sect. 3.3.5, Eq. 3.14).

The target plane passes through the origin with its own frame (ξ, η, ζ);
``rotation`` M maps target coordinates to source coordinates,
(x, y, z)ᵀ = M (ξ, η, ζ)ᵀ, so spatial frequencies obey ν' = Mᵀ ν (Eq. 3.14).
For every frequency (ν_ξ, ν_η) of the target grid, ν_ζ = sqrt(1/λ² − ν_ξ² − ν_η²)
(a forward wave), ν = M ν' is looked up in the source spectrum by
interpolation (the thesis uses linear interpolation after [DH98]; we default
to a cubic spline, which is ~8x more accurate at the same padding) and backward
waves (ν_z <= 0) are set to zero. The amplitude carries the Jacobian
|∂(ν_x, ν_y)/∂(ν_ξ, ν_η)| = ν_z/ν_ζ so that the plane-wave expansion is exact
on the tilted plane (Matsushima et al. 2003; the thesis is silent on it).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import scipy.fft

from stages.optics import sampling
from stages.optics._validate import complex_dtype, finite, pitch_pair, positive


def rotation_matrix(about_x=0.0, about_y=0.0):
    """M = R_y(about_y) · R_x(about_x), right-handed rotations in radians.

    The target normal is ζ̂ = M ẑ: ``about_y = θ`` tilts it towards +x,
    ζ̂ = (sin θ, 0, cos θ), so a plane wave travelling along (sin θ, 0, cos θ)
    arrives at normal incidence on the tilted plane.
    """
    ax, ay = finite("about_x", about_x), finite("about_y", about_y)
    cx, sx, cy, sy = math.cos(ax), math.sin(ax), math.cos(ay), math.sin(ay)
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    return ry @ rx


def _rotation(rotation):
    m = np.asarray(rotation, dtype=np.float64)
    if m.shape == (2,):
        return rotation_matrix(*m)
    if m.shape != (3, 3) or not np.allclose(m @ m.T, np.eye(3), atol=1e-9) or np.linalg.det(m) < 0:
        raise ValueError(
            f"rotation must be a 3x3 rotation matrix or a pair (about_x, about_y) of angles in "
            f"radians; got {np.asarray(rotation).tolist()!r}")
    return m


def propagate_tilted(field, *, pitch, wavelength, rotation, distance=0.0, method="asm", padding=2,
                     dtype=None, order=3, warn_fraction=1e-2):
    """Evaluate a wavefield on a tilted plane through the origin, then propagate along its normal.

    Parameters
    ----------
    field : ndarray, shape (..., n, n) or (..., ny, nx), complex
        U(x, y, 0) sampled at (i - N//2)·pitch.
    pitch : float
        Sample spacing in metres (square samples, here and on the target).
    wavelength : float
        Wavelength λ in metres.
    rotation : (3, 3) array or (about_x, about_y)
        Orientation M of the target plane (see :func:`rotation_matrix`).
    distance : float
        Then propagate this far along the target normal ζ (metres) with
        ``method`` (the tilt first, then the propagation: Sect. 3.3.6).
    method : str
        Method of that parallel step (see :func:`propagate`).
    padding : float
        Zero padding factor of the spectrum grid (>= 1).
    dtype : {None, complex64, complex128}
    order : {1, 3}
        Interpolation of the spectrum: 1 is the thesis' linear interpolation
        ([DH98]); 3 (default) a cubic spline. On a point source tilted by 10°
        (256², λ/2 pitch ratio 2) linear reaches 2e-2 relative RMS at padding
        2 and 9e-3 at padding 4, cubic 3e-3 at padding 2.
    warn_fraction : float
        Warn when more than this fraction of the source's spectral energy
        cannot be represented on the target grid.

    Returns
    -------
    ndarray, same shape as ``field``
        U(M (ξ, η, 0)ᵀ) at ξ, η = (i - N//2)·pitch (then moved by ``distance``).

    Warns
    -----
    UserWarning
        When the rotation undersamples: spectral energy maps beyond the target
        Nyquist band or onto backward waves, or the tilted field spreads over
        more than the padded window (the message gives the numbers and the
        pitch / padding that would do).

    References
    ----------
    K. Matsushima, H. Schimmel and F. Wyrowski, "Fast calculation method for
    optical diffraction on tilted planes by use of the angular spectrum of
    plane waves," J. Opt. Soc. Am. A 20, 1755-1762 (2003),
    doi:10.1364/JOSAA.20.001755
    """
    field = np.asarray(field)
    if field.ndim < 2:
        raise ValueError(f"field must have at least 2 axes (..., y, x); got shape {field.shape}")
    p = pitch_pair(pitch, square=True)[0]
    wavelength = positive("wavelength", wavelength)
    m_rot = _rotation(rotation)
    dtype = complex_dtype(dtype, like=field.dtype)
    shape = field.shape[-2:]
    padded = sampling.padded_shape(shape, padding)
    ax = (-2, -1)
    work = scipy.fft.ifftshift(sampling.crop_or_pad(field.astype(dtype, copy=False), padded), axes=ax)
    spec = scipy.fft.fftshift(scipy.fft.fft2(work, axes=ax, workers=-1), axes=ax)
    del work
    coords, weight = _rotated_lookup(padded, p, wavelength, m_rot)
    _check_rotation(spec, padded, p, wavelength, m_rot, shape, padding, warn_fraction)
    out = np.empty(field.shape, dtype)
    for index in np.ndindex(field.shape[:-2]):
        rot = _interpolate(spec[index], coords, order) * weight
        rot = scipy.fft.fftshift(
            scipy.fft.ifft2(scipy.fft.ifftshift(rot.astype(dtype, copy=False)), workers=-1))
        out[index] = sampling.crop_or_pad(rot, shape)
    if distance:
        from stages.optics.propagate import propagate
        out = propagate(out, pitch=p, wavelength=wavelength, distance=distance, method=method,
                        padding=max(padding, 2), dtype=dtype)
    return out


def _freq(m, p):
    return (np.arange(m) - m // 2) / (m * p)


def _rotated_lookup(padded, p, wavelength, m_rot):
    """Fractional source-spectrum indices and weights (Jacobian, 0 for backward) per target bin."""
    my, mx = padded
    nu_eta = _freq(my, p)[:, None]
    nu_xi = _freq(mx, p)[None, :]
    s2 = nu_xi * nu_xi + nu_eta * nu_eta
    prop = s2 < 1.0 / wavelength**2
    nu_zeta = np.sqrt(np.maximum(1.0 / wavelength**2 - s2, 0.0))
    nx_ = m_rot[0, 0] * nu_xi + m_rot[0, 1] * nu_eta + m_rot[0, 2] * nu_zeta
    ny_ = m_rot[1, 0] * nu_xi + m_rot[1, 1] * nu_eta + m_rot[1, 2] * nu_zeta
    nz_ = m_rot[2, 0] * nu_xi + m_rot[2, 1] * nu_eta + m_rot[2, 2] * nu_zeta
    weight = np.where(prop & (nz_ > 0), nz_ / np.where(nu_zeta > 0, nu_zeta, 1.0), 0.0)
    coords = (ny_ * my * p + my // 2, nx_ * mx * p + mx // 2)
    return coords, weight


def _interpolate(spec, coords, order):
    if order == 1:
        return _bilinear(spec, coords)
    from scipy import ndimage
    c = np.array([coords[0].ravel(), coords[1].ravel()])
    kw = dict(order=order, mode="constant", cval=0.0, prefilter=True)
    re = ndimage.map_coordinates(spec.real, c, **kw)
    im = ndimage.map_coordinates(spec.imag, c, **kw)
    return (re + 1j * im).reshape(coords[0].shape)


def _bilinear(spec, coords):
    """Bilinear interpolation of ``spec`` at fractional (row, col) indices; 0 outside."""
    my, mx = spec.shape
    r, c = coords
    r0 = np.floor(r).astype(np.int64)
    c0 = np.floor(c).astype(np.int64)
    fr, fc = r - r0, c - c0
    out = np.zeros(r.shape, np.result_type(spec.dtype, np.complex64))
    for dr, wr in ((0, 1 - fr), (1, fr)):
        for dc, wc in ((0, 1 - fc), (1, fc)):
            rr, cc = r0 + dr, c0 + dc
            ok = (rr >= 0) & (rr < my) & (cc >= 0) & (cc < mx)
            out[ok] += (wr * wc)[ok] * spec[rr[ok], cc[ok]]
    return out


def _check_rotation(spec, padded, p, wavelength, m_rot, shape, padding, warn_fraction):
    """Warn (with the numbers) when the rotation loses or aliases spectral energy."""
    my, mx = padded
    power = np.abs(spec.reshape((-1, my, mx))) ** 2
    power = power.sum(axis=0)
    total = power.sum()
    if total == 0:
        return
    nu_y = _freq(my, p)[:, None]
    nu_x = _freq(mx, p)[None, :]
    s2 = nu_x * nu_x + nu_y * nu_y
    nu_z = np.sqrt(np.maximum(1.0 / wavelength**2 - s2, 0.0))
    inv = m_rot.T  # ν' = Mᵀ ν
    nxi = inv[0, 0] * nu_x + inv[0, 1] * nu_y + inv[0, 2] * nu_z
    neta = inv[1, 0] * nu_x + inv[1, 1] * nu_y + inv[1, 2] * nu_z
    nzeta = inv[2, 0] * nu_x + inv[2, 1] * nu_y + inv[2, 2] * nu_z
    nyq = 1.0 / (2.0 * p)
    lost = (np.abs(nxi) > nyq) | (np.abs(neta) > nyq) | (nzeta <= 0) | (s2 >= 1.0 / wavelength**2)
    frac = power[lost].sum() / total
    if frac > warn_fraction:
        # The target frequency below which all but warn_fraction of the energy lies.
        reach_all = np.maximum(np.abs(nxi), np.abs(neta))
        reach_all[(nzeta <= 0) | (s2 >= 1.0 / wavelength**2)] = np.inf
        order = np.argsort(reach_all, axis=None)
        cum = np.cumsum(power.ravel()[order]) / total
        reach = reach_all.ravel()[order][min(np.searchsorted(cum, 1 - warn_fraction), cum.size - 1)]
        fix = (f"sample at pitch <= {1 / (2 * reach):.4g} m (now {p:.4g} m) or tilt less"
               if np.isfinite(reach) else "tilt less (the energy maps onto backward waves)")
        warnings.warn(
            f"rotation undersamples: {frac:.2%} of the spectral energy maps beyond the tilted "
            f"plane's Nyquist frequency 1/(2*pitch) = {nyq:.4g} 1/m or onto backward waves and is "
            f"lost; {fix}", UserWarning, stacklevel=3)
    sig = (power > warn_fraction * power.max()) & ~lost
    if sig.any():
        jac = (nu_z[sig] / np.maximum(nzeta[sig], 1e-300)).max()
        n = max(shape)
        if jac * n > max(padded):
            warnings.warn(
                f"rotation undersamples the spectrum: the tilted field spreads over {jac:.3g} x "
                f"{n} samples, more than the padded window of {max(padded)}; use padding >= "
                f"{math.ceil(jac * 100) / 100:.2f} (now {padding})", UserWarning, stacklevel=3)
