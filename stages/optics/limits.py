"""Resolution limits of holograms and light-field views (thesis Appendix A).

All lengths in metres, angles in radians, spatial frequencies in cycles/m.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from scipy import integrate, optimize

from stages.optics._validate import finite, positive

#: Contrast at which two points count as resolved (Rayleigh: a 19 % dip, App. A.2).
RAYLEIGH_THRESHOLD = 0.19


class CircleOfConfusion(NamedTuple):
    """Blur-circle diameters in metres (image side)."""

    defocus: float
    diffraction: float
    total: float


class DepthOfField(NamedTuple):
    """Nearest and farthest distances in focus and their difference (metres)."""

    near: float
    far: float
    extent: float


def circle_of_confusion(distance, *, focal_length, f_number, focus_distance, wavelength=None):
    """Blur-circle diameter of a point at ``distance`` for a lens focused at ``focus_distance``.

    Parameters
    ----------
    distance : float
        Object distance z in metres (> focal_length).
    focal_length : float
        f in metres.
    f_number : float
        N = f / a (a: aperture diameter).
    focus_distance : float
        Distance in focus z_f (> focal_length), metres.
    wavelength : float, optional
        λ in metres; adds the diffraction blur.

    Returns
    -------
    CircleOfConfusion
        ``defocus`` = f² |z − z_f| / (N z (z_f − f)) (geometric optics);
        ``diffraction`` = 2.44 λ N (1 + m), m = f/(z_f − f) (0 without λ);
        ``total`` = sqrt(defocus² + diffraction²).

    Notes
    -----
    Thesis Eq. A.1 writes the defocus circle through the near and far limits
    z_n, z_f of the depth of field, c = f²(z_f − z_n)/(N(2 z_n z_f − f(z_n + z_f)));
    that is this expression for a lens focused at the harmonic mean
    2 z_n z_f/(z_n + z_f), evaluated at z_n or z_f. The thesis notes there is
    no simple exact combination of defocus and diffraction; ``total`` is the
    usual empirical root-sum-square.
    """
    z = positive("distance", distance)
    f = positive("focal_length", focal_length)
    n = positive("f_number", f_number)
    zf = positive("focus_distance", focus_distance)
    for name, v in (("distance", z), ("focus_distance", zf)):
        if v <= f:
            raise ValueError(f"{name}={v!r} m must exceed focal_length={f!r} m for a real image")
    defocus = f * f * abs(z - zf) / (n * z * (zf - f))
    diffraction = 0.0
    if wavelength is not None:
        diffraction = 2.44 * positive("wavelength", wavelength) * n * (1.0 + f / (zf - f))
    return CircleOfConfusion(defocus, diffraction, math.hypot(defocus, diffraction))


def depth_of_field(*, focal_length, f_number, coc, focus_distance):
    """Near and far limits of sharpness for an acceptable blur ``coc`` (thesis Eq. A.2).

    Returns
    -------
    DepthOfField
        near = z f²/(f² + N c (z − f)), far = z f²/(f² − N c (z − f)) (inf
        beyond the hyperfocal distance), extent = far − near, which equals
        Eq. A.2, 2 z N c f² (z − f)/(f⁴ − (N c (z − f))²).
    """
    f = positive("focal_length", focal_length)
    n = positive("f_number", f_number)
    c = positive("coc", coc)
    z = positive("focus_distance", focus_distance)
    if z <= f:
        raise ValueError(f"focus_distance={z!r} m must exceed focal_length={f!r} m")
    k = n * c * (z - f)
    near = z * f * f / (f * f + k)
    far = z * f * f / (f * f - k) if f * f > k else math.inf
    return DepthOfField(near, far, far - near)


def defocus_otf(frequency, *, wavelength, f_number, coc, magnification=0.0):
    """OTF of a defocused, diffraction-limited lens with a circular pupil (Hopkins; Eq. A.3).

    Parameters
    ----------
    frequency : float or array_like
        Spatial frequency ν in cycles/m (image side).
    wavelength : float
        λ in metres.
    f_number : float
        N.
    coc : float
        Geometric defocus blur diameter c in metres (0: in focus).
    magnification : float
        m in s = λ ν N (1 + m).

    Returns
    -------
    ndarray or float
        OTF(s, g) = (4/(π g)) ∫_0^{sqrt(1−s²)} sin(g (sqrt(1−y²) − s)) dy for
        s <= 1 (0 beyond), s = λ ν N (1 + m), g = π ν c.

    Notes
    -----
    The thesis prints the integrand as sin(sqrt(1−y²) − s), dropping the
    factor g; with it, g → 0 gives the diffraction-limited OTF
    (2/π)(arccos s − s sqrt(1−s²)) and small s gives the geometric
    2 J1(g)/g, the two limits the thesis quotes.

    References
    ----------
    H. H. Hopkins, "The frequency response of a defocused optical system,"
    Proc. R. Soc. Lond. A 231, 91-103 (1955), doi:10.1098/rspa.1955.0158
    """
    lam = positive("wavelength", wavelength)
    n = positive("f_number", f_number)
    c = finite("coc", coc)
    if c < 0:
        raise ValueError(f"coc={coc!r} m must be >= 0")
    m = finite("magnification", magnification)
    nu = np.abs(np.asarray(frequency, dtype=np.float64))
    out = np.zeros(nu.shape)
    for i, v in np.ndenumerate(nu):
        s = lam * v * n * (1.0 + m)
        if s >= 1.0:
            continue
        g = math.pi * v * c
        if g < 1e-6:
            out[i] = (2.0 / math.pi) * (math.acos(s) - s * math.sqrt(1.0 - s * s))
            continue
        val, _ = integrate.quad(lambda y: math.sin(g * (math.sqrt(1.0 - y * y) - s)),
                                0.0, math.sqrt(1.0 - s * s), limit=200)
        out[i] = 4.0 / (math.pi * g) * val
    return out if out.ndim else float(out)


def max_resolved_frequency(*, wavelength, f_number, coc, magnification=0.0,
                           threshold=RAYLEIGH_THRESHOLD):
    """Lowest frequency (cycles/m) where :func:`defocus_otf` falls to ``threshold`` (App. A.2).

    The Rayleigh criterion (a 19 % dip between two points) applied to the
    OTF: frequencies below the result are transferred with contrast >=
    ``threshold``.
    """
    cutoff = 1.0 / (positive("wavelength", wavelength) * positive("f_number", f_number)
                    * (1.0 + finite("magnification", magnification)))
    fn = lambda v: defocus_otf(v, wavelength=wavelength, f_number=f_number, coc=coc,  # noqa: E731
                               magnification=magnification) - threshold
    grid = np.linspace(0.0, cutoff, 401)
    vals = np.array([fn(v) for v in grid])
    below = np.nonzero(vals < 0)[0]
    if below.size == 0:
        return cutoff
    j = below[0]
    return optimize.brentq(fn, grid[j - 1], grid[j], xtol=cutoff * 1e-10)


def angular_sampling(*, wavelength, aperture):
    """Δα = arcsin(λ / a): the angle between neighbouring plane waves of an aperture a (App. A.3)."""
    ratio = positive("wavelength", wavelength) / positive("aperture", aperture)
    if ratio > 1:
        raise ValueError(f"aperture={aperture!r} m is smaller than the wavelength; no angular sampling")
    return math.asin(ratio)


def max_field_of_view(*, wavelength, pitch):
    """Full field of view 2·arcsin(λ / (2Δu)) of a hologram with sample size Δu (App. A.4).

    The thesis' α = arcsin(λ/(2Δu)) is the largest angle to the axis (a phase
    step of π per sample, Nyquist); the field of view spans ±α, which is what
    this returns (an angle comparable to ``fov`` of the wave camera). For
    Δu <= λ/2 every direction is sampled: π.
    """
    ratio = positive("wavelength", wavelength) / (2.0 * positive("pitch", pitch))
    return math.pi if ratio >= 1 else 2.0 * math.asin(ratio)


def speckle_size(*, wavelength, distance, aperture):
    """Speckle size d_sp = λ b / a for a point at distance b and an aperture a (App. A.3)."""
    return (positive("wavelength", wavelength) * positive("distance", distance)
            / positive("aperture", aperture))
