"""The wave camera: thin lens, apertures, apodization, directions to pixels (thesis Sect. 4.4.1).

Image convention (shared with the light fields): the camera sits at the
aperture plane z = 0 looking along −z into the scene, up = +y. Image column s
grows with +x, row t grows with −y (row 0 = top), pixel centres at integers,
principal point ((h−1)/2, (w−1)/2) in (t, s). A scene point at (X, Y, −Z)
sends light that arrives travelling (α, β, γ) = (−X, −Y, Z)/R (towards +z),
so α < 0 for a point at +x, and it lands on

    s = (w−1)/2 − f_px·α/γ,   t = (h−1)/2 + f_px·β/γ,   f_px = (h/2) / tan(θ/2),

i.e. s = (w−1)/2 + f_px·X/Z and t = (h−1)/2 − f_px·Y/Z, the pinhole
projection of the light fields. θ is the vertical field of view (edge to edge
of the image), square pixels, so the horizontal half-angle has
tan = (w/h)·tan(θ/2) (Eq. 4.6 with aspect ratio r_a = w/h).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.fft

from stages.optics._validate import complex_dtype, finite, pair, pitch_pair, positive, shape2
from stages.optics.waves import TWO_PI, accurate_phase, grid


def thin_lens(shape, *, pitch, wavelength, focal_length, center=(0.0, 0.0), dtype=np.complex64):
    """Phase of a thin lens, L = e^{−ikr}, r = sqrt(x² + y² + f²) (thesis Eq. 4.8).

    Parameters
    ----------
    shape : (ny, nx)
    pitch : float or (py, px)
        Sample spacing in metres.
    wavelength : float
        λ in metres.
    focal_length : float
        f in metres; > 0 converging. A negative f gives the diverging lens
        e^{+ik r}.
    center : (x0, y0)
        Lens axis in metres.
    dtype : {complex64, complex128}

    Returns
    -------
    L : ndarray (ny, nx)
        Multiplying a spherical wave A e^{ikr}/r from the axial point at
        distance f by L leaves A/r, a plane wave of varying amplitude
        (Eq. 4.9); a plane wave times L converges to (x0, y0, f).
    """
    dtype = complex_dtype(dtype)
    real = np.float32 if dtype == np.complex64 else np.float64
    f = finite("focal_length", focal_length)
    if f == 0:
        raise ValueError("focal_length=0 is not a lens; use focal_length != 0 (metres)")
    wavelength = positive("wavelength", wavelength)
    x0, y0 = pair("center", center)
    y, x = grid(shape, pitch)
    rho2 = ((x - x0) ** 2 + (y - y0) ** 2).astype(real)
    phase = accurate_phase(TWO_PI / wavelength, f, rho2, dtype=real)
    out = np.empty(phase.shape, dtype)
    np.cos(phase, out=out.real)
    np.sin(phase, out=out.imag)
    if f > 0:
        np.conjugate(out, out=out)
    return out


def aperture_mask(shape, *, pitch, size, kind="circular", image=None, center=(0.0, 0.0)):
    """A transmission mask: circular, rectangular or any image.

    Parameters
    ----------
    shape : (ny, nx)
    pitch : float or (py, px)
        Sample spacing in metres.
    size : float or (height, width)
        Diameter (circular; a pair gives an ellipse) or side lengths in metres.
    kind : {"circular", "rectangular", "image"}
    image : ndarray (h, w), optional
        For ``kind="image"``: transmission in [0, 1], row 0 at the top (+y),
        stretched over ``size`` and sampled bilinearly.
    center : (x0, y0)
        Aperture centre in metres.

    Returns
    -------
    ndarray (ny, nx), float32
        Circular: 1 where ((x−x0)/(w/2))² + ((y−y0)/(h/2))² <= 1. Rectangular:
        1 on the half-open box −w/2 <= x−x0 < w/2 (so a width of n·pitch
        holds exactly n samples). Image: the interpolated transmission, 0
        outside the box.
    """
    sy, sx = _size(size)
    x0, y0 = pair("center", center)
    y, x = grid(shape, pitch)
    u, v = x - x0, y - y0
    if kind == "circular":
        return ((u / (sx / 2)) ** 2 + (v / (sy / 2)) ** 2 <= 1.0).astype(np.float32)
    if kind == "rectangular":
        inside = (u >= -sx / 2) & (u < sx / 2) & (v >= -sy / 2) & (v < sy / 2)
        return inside.astype(np.float32)
    if kind == "image":
        if image is None:
            raise ValueError("kind='image' needs image=<2-D array of transmissions in [0, 1]>")
        img = np.asarray(image, dtype=np.float64)
        if img.ndim != 2:
            raise ValueError(f"image must be a 2-D array (h, w); got shape {img.shape}")
        h, w = img.shape
        # Image pixel centres span the box; row 0 is the top (+y).
        col = (u / sx + 0.5) * w - 0.5
        row = (0.5 - v / sy) * h - 0.5
        col, row = np.broadcast_arrays(col, row)
        out = _bilinear_real(img, row, col)
        out[np.broadcast_to((np.abs(u) > sx / 2) | (np.abs(v) > sy / 2), out.shape)] = 0
        return out.astype(np.float32)
    raise ValueError(f"kind={kind!r} must be 'circular', 'rectangular' or 'image'")


def apodization(shape, *, pitch, size, kind="cosine", aperture="rectangular", center=(0.0, 0.0)):
    """Cosine tapering window over an aperture, 1 at its centre and 0 at its border.

    Parameters
    ----------
    shape : (ny, nx)
    pitch : float or (py, px)
    size : float or (height, width)
        Aperture extent in metres (diameter for circular).
    kind : {"cosine", "hann"}
        ``"cosine"``: cos(π u / W) (thesis Sect. 4.4.1); ``"hann"``: its
        square, a smoother taper with lower sidelobes.
    aperture : {"rectangular", "circular"}
        Separable product over x and y, or radial in the (elliptic) radius.
    center : (x0, y0)

    Returns
    -------
    ndarray (ny, nx), float32
        The window; 0 outside the aperture (so it is the aperture too).
    """
    sy, sx = _size(size)
    x0, y0 = pair("center", center)
    y, x = grid(shape, pitch)
    u, v = (x - x0) / sx, (y - y0) / sy
    if aperture == "rectangular":
        w = np.cos(np.pi * np.clip(u, -0.5, 0.5)) * np.cos(np.pi * np.clip(v, -0.5, 0.5))
        w = w * ((np.abs(u) <= 0.5) & (np.abs(v) <= 0.5))
    elif aperture == "circular":
        rho = np.sqrt(u * u + v * v)
        w = np.where(rho <= 0.5, np.cos(np.pi * np.minimum(rho, 0.5)), 0.0)
    else:
        raise ValueError(f"aperture={aperture!r} must be 'rectangular' or 'circular'")
    if kind == "hann":
        w = w * w
    elif kind != "cosine":
        raise ValueError(f"kind={kind!r} must be 'cosine' or 'hann'")
    return np.asarray(w, dtype=np.float32)


def focal_length_px(fov, resolution):
    """Focal length in pixels, (h/2)/tan(θ/2), for vertical field of view θ (radians)."""
    h, w = shape2("resolution", resolution)
    fov = positive("fov", fov)
    if fov >= math.pi:
        raise ValueError(f"fov={fov!r} rad must be < pi (180 degrees) for a pinhole image")
    return (h / 2.0) / math.tan(fov / 2.0)


def directions_to_pixels(alpha, beta, *, fov, resolution):
    """Pixel coordinates (t, s) where light arriving with direction cosines (α, β) lands (Eq. 4.6).

    Parameters
    ----------
    alpha, beta : array_like
        Direction cosines of the arriving light (α² + β² < 1, travelling +z).
    fov : float
        Vertical field of view θ in radians.
    resolution : (h, w)
        Image rows and columns.

    Returns
    -------
    t, s : ndarray
        Row and column (floats, pixel centres at integers):
        s = (w−1)/2 − f_px α/γ, t = (h−1)/2 + f_px β/γ (see the module
        docstring: a point at +x appears at larger s).
    """
    f_px = focal_length_px(fov, resolution)
    h, w = shape2("resolution", resolution)
    alpha, beta = np.asarray(alpha, dtype=np.float64), np.asarray(beta, dtype=np.float64)
    gamma = np.sqrt(np.maximum(1.0 - alpha * alpha - beta * beta, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (w - 1) / 2.0 - f_px * alpha / gamma
        t = (h - 1) / 2.0 + f_px * beta / gamma
    return t, s


def pixels_to_directions(t, s, *, fov, resolution):
    """Inverse of :func:`directions_to_pixels`: direction cosines (α, β) of pixel (t, s).

    Eq. 4.6 with u/s_x = (s − (w−1)/2)/f_px, v/s_y = −(t − (h−1)/2)/f_px:
    α = −(u/s_x)/sqrt((u/s_x)² + (v/s_y)² + 1), β likewise.
    """
    f_px = focal_length_px(fov, resolution)
    h, w = shape2("resolution", resolution)
    a = (np.asarray(s, dtype=np.float64) - (w - 1) / 2.0) / f_px
    b = -(np.asarray(t, dtype=np.float64) - (h - 1) / 2.0) / f_px
    n = np.sqrt(a * a + b * b + 1.0)
    return -a / n, -b / n


def render_aperture(field, *, pitch, wavelength, focal_length=None, fov, resolution,
                    aperture_size=None, aperture="rectangular", apodize="cosine", mask=None,
                    center=(0.0, 0.0), padding=2):
    """The image seen through an aperture of a wavefield (thesis Sect. 4.4.1).

    Lens, apodize, FFT, map directions to pixels: the angular spectrum of the
    field behind the lens holds one plane wave per direction, which Eq. 4.6
    maps onto the image (bilinear interpolation of its intensity).

    Parameters
    ----------
    field : ndarray (..., ny, nx), complex
        Wavefield on the aperture plane z = 0, sampled at (i − N//2)·pitch.
    pitch : float or (py, px)
    wavelength : float
        λ in metres.
    focal_length : float, optional
        Thin lens (Eq. 4.8): points at this distance in front of the camera
        are in focus (Eq. 4.9). None: a pinhole focused at infinity.
    fov : float
        Vertical field of view θ in radians.
    resolution : (h, w)
    aperture_size : float or (height, width), optional
        Aperture extent in metres (default: the whole field).
    aperture : {"rectangular", "circular"}
    apodize : {"cosine", "hann", None}
        Taper over the aperture (None: a hard-edged aperture).
    mask : ndarray (ny, nx), optional
        Extra transmission, e.g. :func:`aperture_mask` with ``kind="image"``.
    center : (x0, y0)
        Aperture and lens centre in metres.
    padding : float
        FFT size / field size (>= 1): finer angular sampling than λ/W.

    Returns
    -------
    ndarray (..., h, w), float32
        Intensity; 1 is the peak of a unit-amplitude plane wave at normal
        incidence through the same (apodized) aperture. Pixels looking
        beyond the sampled band (|α| > λ/(2p)) are 0.

    Notes
    -----
    FFT convention: A[m] = Σ U[n] e^{−2πi m n / M}, so the plane wave
    e^{ik(αx + βy)} peaks at ν = (α, β)/λ; the spectrum is fftshift-ed, bin
    j ↔ ν = (j − M//2)/(M·pitch). Angular resolution is λ/W for an aperture
    of width W (Sect. 4.4.1 "Resolution"); with pixels much coarser than
    λ/(M p) the bilinear lookup undersamples the spectrum.
    """
    field = np.asarray(field)
    if field.ndim < 2:
        raise ValueError(f"field must have at least 2 axes (..., y, x); got shape {field.shape}")
    py, px = pitch_pair(pitch)
    wavelength = positive("wavelength", wavelength)
    shape = field.shape[-2:]
    size = (shape[0] * py, shape[1] * px) if aperture_size is None else _size(aperture_size)
    if apodize is None:
        weight = aperture_mask(shape, pitch=(py, px), size=size,
                               kind="circular" if aperture == "circular" else "rectangular",
                               center=center)
    else:
        weight = apodization(shape, pitch=(py, px), size=size, kind=apodize, aperture=aperture,
                             center=center)
    if mask is not None:
        weight = weight * np.asarray(mask, dtype=np.float32)
    norm = float(np.sum(weight, dtype=np.float64)) ** 2
    if norm == 0:
        raise ValueError("the aperture (aperture_size, mask) lets no light through")
    dtype = complex_dtype(None, like=field.dtype)
    u = field * weight
    if focal_length is not None:
        u = u * thin_lens(shape, pitch=(py, px), wavelength=wavelength, focal_length=focal_length,
                          center=center, dtype=dtype)
    if finite("padding", padding) < 1:
        raise ValueError(f"padding={padding!r} must be >= 1 (FFT size / field size)")
    m = tuple(scipy.fft.next_fast_len(math.ceil(padding * n - 1e-9)) for n in shape)
    # Origin (sample N//2) to index 0 so the spectrum's phase refers to the aperture centre.
    work = scipy.fft.ifftshift(_pad_centered(u, m), axes=(-2, -1))
    spec = scipy.fft.fftshift(scipy.fft.fft2(work, axes=(-2, -1), workers=-1), axes=(-2, -1))
    intensity = (spec.real ** 2 + spec.imag ** 2) / norm
    h, w = shape2("resolution", resolution)
    t, s = np.meshgrid(np.arange(h), np.arange(w), indexing="ij")
    alpha, beta = pixels_to_directions(t, s, fov=fov, resolution=(h, w))
    row = m[0] // 2 + beta / wavelength * m[0] * py
    col = m[1] // 2 + alpha / wavelength * m[1] * px
    out = np.empty(field.shape[:-2] + (h, w), np.float32)
    for index in np.ndindex(field.shape[:-2]):
        out[index] = _bilinear_real(intensity[index], row, col)
    return out


def _pad_centered(u, m):
    out = np.zeros(u.shape[:-2] + tuple(m), u.dtype)
    ny, nx = u.shape[-2:]
    oy, ox = m[0] // 2 - ny // 2, m[1] // 2 - nx // 2
    out[..., oy:oy + ny, ox:ox + nx] = u
    return out


def _bilinear_real(img, row, col):
    """Bilinear interpolation of a 2-D array at fractional (row, col); 0 outside."""
    h, w = img.shape
    r0 = np.floor(row).astype(np.int64)
    c0 = np.floor(col).astype(np.int64)
    fr, fc = row - r0, col - c0
    out = np.zeros(np.shape(row), np.float64)
    for dr, wr in ((0, 1 - fr), (1, fr)):
        for dc, wc in ((0, 1 - fc), (1, fc)):
            rr, cc = r0 + dr, c0 + dc
            ok = (rr >= 0) & (rr < h) & (cc >= 0) & (cc < w)
            out[ok] += (wr * wc)[ok] * img[rr[ok], cc[ok]]
    return out


def _size(size):
    v = np.atleast_1d(np.asarray(size, dtype=np.float64))
    if v.ndim != 1 or v.size not in (1, 2):
        raise ValueError(f"size={size!r} must be one length or (height, width) in metres")
    sy, sx = positive("size", v[0]), positive("size", v[-1])
    return sy, sx
