"""Elementary waves evaluated on a plane: spherical and plane waves (thesis Sect. 3.3.2).

Conventions (shared by every optics kernel): time dependence e^{-iωt}, so
e^{+ikr}/r is a wave diverging from its source; light travels towards +z;
sample i of an N-sample axis with pitch p sits at (i - N//2)·p, so array row
index grows with +y and column index with +x.

float32 phase accuracy
----------------------
k·r is about 10^6 rad at 10 cm for visible light, and float32 keeps only
~7 digits, so a naive float32 ``k*r`` is off by ~0.1 rad (the relative error
of the wave is ~5 %). :func:`accurate_phase` splits

    k·r = (k·|z| mod 2π) + k·ρ² / (r + |z|),   r = sqrt(ρ² + z²),

computing the large first term in float64 (per source, cheap) and the small
second term in float32 (per pixel), which keeps ~6e-5 relative error.
"""

from __future__ import annotations

import math

import numpy as np

from stages.optics._validate import complex_dtype, finite, pitch_pair, positive, shape2

TWO_PI = 2.0 * math.pi


def grid(shape, pitch):
    """Sample coordinates of a plane, as an open grid.

    Parameters
    ----------
    shape : (ny, nx)
        Number of samples along y (rows) and x (columns).
    pitch : float or (py, px)
        Sample spacing in metres.

    Returns
    -------
    y : ndarray, shape (ny, 1), float64
        y coordinate of each row in metres, ``(i - ny//2) * py``.
    x : ndarray, shape (1, nx), float64
        x coordinate of each column in metres, ``(j - nx//2) * px``.

    Notes
    -----
    The centre sample ``N//2`` sits at the origin, where ``np.fft.fftshift``
    puts zero frequency; for even N this is the shared convention
    (i - N/2)·p exactly. ``y`` and ``x`` broadcast to (ny, nx).
    """
    ny, nx = shape2("shape", shape)
    py, px = pitch_pair(pitch)
    y = (np.arange(ny, dtype=np.float64) - ny // 2) * py
    x = (np.arange(nx, dtype=np.float64) - nx // 2) * px
    return y[:, None], x[None, :]


def accurate_phase(k, dz, rho2, *, dtype=np.float32):
    """k·r for r = sqrt(ρ² + dz²), accurate in float32.

    Parameters
    ----------
    k : float
        Wave number 2π/λ in rad/m.
    dz : float or ndarray
        Axial distance in metres (sign ignored); float64 recommended.
    rho2 : ndarray
        Squared lateral distance ρ² in m², broadcastable with ``dz``.
    dtype : {float32, float64}
        Precision of the per-pixel part.

    Returns
    -------
    phase : ndarray of ``dtype``
        A phase equal to k·r modulo 2π, with |error| ≈ 6e-5·(k·ρ²/(r+|z|))
        relative in float32 instead of ~1e-7·k·r.

    Notes
    -----
    k·r = k·|z| + k·(r − |z|) and r − |z| = ρ²/(r + |z|) (no cancellation).
    The first term is reduced modulo 2π in float64. Used for spherical waves
    (thesis Eq. 3.5) and the thin lens (Eq. 4.8).
    """
    dtype = np.dtype(dtype)
    az = np.abs(np.asarray(dz, dtype=np.float64))
    base = np.mod(k * az, TWO_PI).astype(dtype)
    rho2 = np.asarray(rho2, dtype=dtype)
    azd = az.astype(dtype)
    r = np.sqrt(rho2 + azd * azd)
    return base + dtype.type(k) * rho2 / (r + azd)


def spherical_phase(x, y, *, wavelength, source, dtype=np.float32):
    """Phase k·r and distance r from a point source to points (x, y, 0).

    Parameters
    ----------
    x, y : array_like
        Coordinates of the evaluation points in metres (broadcastable, any
        shape: a grid from :func:`grid` or arbitrary pixel coordinates).
    wavelength : float
        Wavelength λ in metres.
    source : (x0, y0, z0)
        Source position in metres (z0 < 0 for a source in the scene).
    dtype : {float32, float64}
        Precision of the returned arrays.

    Returns
    -------
    phase : ndarray
        k·r reduced as in :func:`accurate_phase` (equal to k·r mod 2π).
    r : ndarray
        Distance to the source in metres.
    """
    wavelength = positive("wavelength", wavelength)
    x0, y0, z0 = _source(source)
    dtype = np.dtype(dtype)
    dx = np.asarray(x, dtype=np.float64) - x0
    dy = np.asarray(y, dtype=np.float64) - y0
    rho2 = (dx * dx + dy * dy).astype(dtype)
    k = TWO_PI / wavelength
    phase = accurate_phase(k, z0, rho2, dtype=dtype)
    r = np.sqrt(rho2 + dtype.type(z0 * z0))
    return phase, r


def spherical_wave(shape, *, pitch, wavelength, source=(0.0, 0.0, -0.1), amplitude=1.0,
                   phase=0.0, dtype=np.complex64):
    """A spherical wave A·e^{i(kr+φ)}/r evaluated on the plane z = 0.

    Parameters
    ----------
    shape : (ny, nx)
        Samples of the plane.
    pitch : float or (py, px)
        Sample spacing in metres.
    wavelength : float
        Wavelength λ in metres.
    source : (x0, y0, z0)
        Source position in metres; z0 < 0 puts it in the scene, so the wave
        diverges towards +z through the plane. z0 must not be 0.
    amplitude : float
        A, the amplitude at unit distance (field·m).
    phase : float
        φ, initial phase at the source in radians.
    dtype : {complex64, complex128}
        Output precision; the phase is split as in :func:`accurate_phase`.

    Returns
    -------
    U : ndarray, shape (ny, nx)
        U = A e^{i(kr + φ)} / r with r the distance from ``source`` to each
        sample (i - N//2)·pitch.

    Notes
    -----
    Thesis Eq. 3.5 (written there e^{ikr+φ0}; the phase belongs in the
    exponent's imaginary part). For z0 > 0 this is still Eq. 3.5, a wave
    diverging from a point in front of the plane (travelling −z here); a wave
    converging towards that point is its complex conjugate.
    """
    dtype = complex_dtype(dtype)
    real = np.float32 if dtype == np.complex64 else np.float64
    x0, y0, z0 = _source(source)
    if z0 == 0.0:
        raise ValueError("source z0=0 puts the point on the plane (r = 0 there); use z0 != 0")
    y, x = grid(shape, pitch)
    ph, r = spherical_phase(x, y, wavelength=wavelength, source=(x0, y0, z0), dtype=real)
    ph = ph + real(np.mod(finite("phase", phase), TWO_PI))
    out = np.empty(ph.shape, dtype)
    np.cos(ph, out=out.real)
    np.sin(ph, out=out.imag)
    out *= real(finite("amplitude", amplitude)) / r
    return out


def plane_wave(shape, *, pitch, wavelength, direction=(0.0, 0.0), amplitude=1.0, phase=0.0,
               dtype=np.complex64):
    """A plane wave A·e^{i(k·r + φ)} evaluated on the plane z = 0.

    Parameters
    ----------
    shape : (ny, nx)
        Samples of the plane.
    pitch : float or (py, px)
        Sample spacing in metres.
    wavelength : float
        Wavelength λ in metres.
    direction : (α, β) or (α, β, γ)
        Direction cosines of the propagation direction; γ (> 0, towards +z)
        follows from α² + β² + γ² = 1 and is only checked if given.
    amplitude, phase : float
        A and φ (radians) at the origin.
    dtype : {complex64, complex128}
        Output precision.

    Returns
    -------
    U : ndarray, shape (ny, nx)
        U = A e^{i(k(αx + βy) + φ)}; its angular spectrum peaks at
        (ν_x, ν_y) = (α/λ, β/λ) (thesis Sect. 3.3.5).

    Notes
    -----
    Thesis Eq. 3.6 on z = 0. Separable: built from one row and one column of
    phase in float64 (reduced mod 2π), so it costs one complex multiply per
    sample and no float32 phase error.
    """
    wavelength = positive("wavelength", wavelength)
    alpha, beta = _direction(direction)
    dtype = complex_dtype(dtype)
    y, x = grid(shape, pitch)
    k = TWO_PI / wavelength
    row = np.exp(1j * np.mod(k * alpha * x + finite("phase", phase), TWO_PI))
    col = np.exp(1j * np.mod(k * beta * y, TWO_PI))
    return (finite("amplitude", amplitude) * col * row).astype(dtype)


def _source(source):
    try:
        x0, y0, z0 = (float(v) for v in source)
    except (TypeError, ValueError):
        raise ValueError(f"source={source!r} must be a point (x0, y0, z0) in metres") from None
    for v in (x0, y0, z0):
        if not math.isfinite(v):
            raise ValueError(f"source={source!r} must be finite")
    return x0, y0, z0


def _direction(direction):
    d = [float(v) for v in direction]
    if len(d) not in (2, 3):
        raise ValueError(f"direction={direction!r} must be (alpha, beta) or (alpha, beta, gamma)")
    alpha, beta = d[0], d[1]
    if alpha * alpha + beta * beta > 1.0:
        raise ValueError(
            f"direction={direction!r}: alpha^2 + beta^2 = {alpha * alpha + beta * beta:.4g} > 1 "
            "is evanescent, not a plane wave; direction cosines need alpha^2 + beta^2 <= 1")
    if len(d) == 3 and not math.isclose(alpha * alpha + beta * beta + d[2] * d[2], 1.0, abs_tol=1e-9):
        raise ValueError(f"direction={direction!r} is not a unit vector (alpha^2+beta^2+gamma^2 != 1)")
    if len(d) == 3 and d[2] < 0:
        raise ValueError(f"direction={direction!r}: gamma < 0 travels towards -z; waves here travel +z")
    return alpha, beta
