"""Light-field camera geometry in direction cosines, and how big an aperture may be.

Conventions (team brief): the hologram plane is z = 0, the scene lies at
z < 0, light travels +z. Camera (v, u) of a light field sits at
x = (u - uc) b, y = -(v - vc) b; pixel (t, s) of every view looks at the
same point of the focus plane Z = Z_f,

    X_f = Z_f (s - (w-1)/2) / f_px,   Y_f = -Z_f (t - (h-1)/2) / f_px,

which is the "sensor shifted so that the focus plane has zero disparity"
convention written as a sheared frustum.
"""

from __future__ import annotations

import math

import numpy as np


def view_centres(grid, baseline):
    """Camera positions of a light-field grid on the hologram plane.

    Parameters
    ----------
    grid : (int, int)
        (nv, nu) views.
    baseline : float
        Distance between neighbouring cameras, metres.

    Returns
    -------
    y, x : ndarray, shapes (nv,), (nu,)
        y of view row v is -(v - vc) b, x of view column u is (u - uc) b, metres.
    """
    nv, nu = (int(n) for n in grid)
    x = (np.arange(nu) - (nu - 1) / 2) * baseline
    y = -(np.arange(nv) - (nv - 1) / 2) * baseline
    return y, x


def pixel_directions(resolution, *, focal_length_px, focus_distance, centre=(0.0, 0.0),
                     look_at=None, dtype=np.float64):
    """Direction cosines of the light that reaches a camera pixel.

    Parameters
    ----------
    resolution : (int, int)
        Image (h, w) in pixels.
    focal_length_px : float
        Focal length in pixels (f_px).
    focus_distance : float
        Z_f > 0, metres: the plane the pixels look at.
    centre : (float, float)
        (x, y) of the camera (aperture centre) on the hologram plane, metres.
    look_at : (float, float) or None
        (x, y) of the focus-plane point seen by the principal point. None:
        (0, 0), the light-field convention (every view looks at the same
        focus-plane points). Give ``centre`` for an ordinary pinhole camera.
    dtype : numpy dtype
        Of the (h, w) results; the 1-D pixel offsets are always float64.

    Returns
    -------
    alpha, beta : ndarray, shape (h, w), ``dtype``
        x and y direction cosines of the propagation direction of light
        arriving at ``centre`` from the focus-plane point of each pixel
        (alpha < 0 for a point to the right of the camera: that light runs
        towards -x).
    distance : ndarray, shape (h, w)
        Distance from the camera centre to that focus-plane point, metres.

    Notes
    -----
    This is thesis Eq. 4.6 (perspective distortion between directional
    cosines and image pixels) written for the team's pixel convention:
    column s grows with +x, row t with -y, principal point at
    ((w-1)/2, (h-1)/2).
    """
    h, w = (int(n) for n in resolution)
    x0, y0 = (0.0, 0.0) if look_at is None else look_at
    s = np.arange(w, dtype=np.float64)
    t = np.arange(h, dtype=np.float64)
    xf = x0 + focus_distance * (s - (w - 1) / 2) / focal_length_px
    yf = y0 - focus_distance * (t - (h - 1) / 2) / focal_length_px
    dx = (centre[0] - xf).astype(dtype)[None, :]
    dy = (centre[1] - yf).astype(dtype)[:, None]
    dist = np.sqrt(dx * dx + dy * dy + dtype(focus_distance ** 2))
    return dx / dist, dy / dist, dist


def aperture_for_resolution(wavelength, angular_resolution):
    """Aperture width whose smallest angular step is ``angular_resolution``.

    Returns a = lambda / sin(delta_alpha) in metres: the inverse of
    delta_alpha = arcsin(lambda / a) (thesis Sect. 6.5, App. A.3).
    """
    if not 0 < angular_resolution < math.pi / 2:
        raise ValueError(f"angular_resolution={angular_resolution!r} rad must be in (0, pi/2)")
    return wavelength / math.sin(angular_resolution)


def inverse_depth_spread(depth_range, focus_distance):
    """delta = max |1/Z - 1/Z_f| over Z in ``depth_range`` (1/metres)."""
    near, far = depth_range
    return max(abs(1.0 / near - 1.0 / focus_distance), abs(1.0 / far - 1.0 / focus_distance))


def aperture_for_depth_of_field(wavelength, *, angular_resolution, focus_distance, depth_range):
    """Largest aperture whose depth of field holds ``depth_range`` (the DoF fit).

    Parameters
    ----------
    wavelength : float
        Metres.
    angular_resolution : float
        The circle of confusion allowed, as an angle (radians): one output pixel.
    focus_distance : float
        Z_f of the lens function, metres.
    depth_range : (float, float)
        Nearest and farthest scene depth Z > 0, metres.

    Returns
    -------
    aperture : float
        Metres; ``inf`` when the whole range lies on the focus plane.
    sharp : bool
        False when no aperture keeps the blur within one angular step: then
        ``aperture`` is the one of least blur, sqrt(lambda / delta).

    Notes
    -----
    Thesis Sect. 6.6.2 and App. A.1-A.2 ask for "a tight fit of the DoF
    around the object including diffraction" but give no closed form for
    defocus and diffraction together. We add the two angular blurs: a lens
    that collimates light from Z_f leaves a point at depth Z spread over
    a |1/Z - 1/Z_f| radians (geometric CoC seen from the aperture), and
    diffraction adds lambda / a (App. A.3). Requiring
    a delta + lambda / a <= delta_alpha gives the interval
    a = (delta_alpha +- sqrt(delta_alpha^2 - 4 lambda delta)) / (2 delta),
    whose upper end is returned. The lower end tends to lambda/delta_alpha,
    the resolution aperture, as delta -> 0.
    """
    delta = inverse_depth_spread(depth_range, focus_distance)
    if delta == 0:
        return math.inf, True
    disc = angular_resolution ** 2 - 4 * wavelength * delta
    if disc < 0:
        return math.sqrt(wavelength / delta), False
    return (angular_resolution + math.sqrt(disc)) / (2 * delta), True


def samples_for(aperture, pitch):
    """Even number of hologram samples covering ``aperture`` metres (at least 2)."""
    n = int(round(aperture / pitch))
    return max(2, n + (n % 2))
