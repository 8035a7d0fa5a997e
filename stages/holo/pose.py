"""Camera pose for the wave camera: frame, visibility checks, pixel directions (Eq. 4.6).

The camera's local frame is (right r, up u', n = -forward): light from the scene reaches the
aperture travelling along +n, so the aperture plane is an ordinary "z = 0, light travels +z"
plane in local coordinates (x' along r, y' along u').
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


class CameraPlacementError(ValueError):
    """The camera cannot see the hologram (behind its plane or facing away)."""


@dataclass(frozen=True)
class CameraPose:
    """Position (m) and orthonormal axes of a camera; ``forward`` points into the scene."""

    position: np.ndarray
    right: np.ndarray
    up: np.ndarray
    forward: np.ndarray

    @property
    def parallel(self):
        """True if the aperture is parallel to the hologram with unrotated axes."""
        return bool(np.allclose(self.forward, (0, 0, -1), atol=1e-9) and np.allclose(self.right, (1, 0, 0), atol=1e-9))

    def rotation(self):
        """3x3 matrix whose rows are the local axes (r, u', n) in world coordinates."""
        return np.stack([self.right, self.up, -self.forward])


def camera_pose(position, look_at, up):
    """Camera frame from position, look-at point and up vector (all in metres, world frame).

    Raises
    ------
    CameraPlacementError
        If the camera is behind the hologram plane (z < 0: the scene side, where the hologram's
        light does not go) or does not face the hologram (forward z component >= 0).
    ValueError
        If ``up`` is parallel to the viewing direction or ``look_at`` equals ``position``.
    """
    p = np.asarray(position, np.float64).reshape(3)
    d = np.asarray(look_at, np.float64).reshape(3) - p
    if np.linalg.norm(d) == 0:
        raise ValueError(f"look_at: {tuple(look_at)} equals position; give a point the camera looks at")
    fwd = d / np.linalg.norm(d)
    if p[2] < 0:
        raise CameraPlacementError(
            f"position: z = {p[2]:.4g} m puts the camera behind the hologram plane z = 0 (on the scene side); "
            "the hologram's light travels +z, so place the camera at z >= 0")
    if fwd[2] >= -1e-12:
        raise CameraPlacementError(
            f"look_at: the camera at {tuple(p)} looks along {tuple(np.round(fwd, 4))}, away from the hologram "
            "plane z = 0; give a look_at point with smaller z than the position (towards the scene)")
    r = np.cross(fwd, np.asarray(up, np.float64).reshape(3))
    if np.linalg.norm(r) < 1e-9:
        raise ValueError(f"up: {tuple(up)} is parallel to the viewing direction; give another up vector")
    r /= np.linalg.norm(r)
    return CameraPose(p, r, np.cross(r, fwd), fwd)


def pixel_direction_cosines(resolution, focal_length_px, principal_point=None):
    """Local direction cosines (alpha, beta) of the light arriving at each pixel (thesis Eq. 4.6).

    Parameters
    ----------
    resolution : (h, w)
    focal_length_px : float
        f_px = (h/2) / tan(fov_y/2).
    principal_point : (c_s, c_t), optional
        Default the image centre ((w - 1)/2, (h - 1)/2).

    Returns
    -------
    alpha, beta : ndarray, shape (h, w)
        Direction cosines along the camera's right and up axes of the plane wave imaged at the
        pixel: a scene point seen at x_n = (s - c_s)/f, y_n = -(t - c_t)/f sends light along
        alpha = -x_n / sqrt(x_n^2 + y_n^2 + 1), beta = -y_n / sqrt(...).

    Notes
    -----
    Eq. 4.6 with u/s_x = x_n, v/s_y = y_n (s_y = 1/tan(theta/2) in normalised image
    coordinates is f_px in pixels).
    """
    h, w = resolution
    cs, ct = principal_point if principal_point is not None else ((w - 1) / 2, (h - 1) / 2)
    xn = (np.arange(w) - cs)[None, :] / focal_length_px
    yn = -(np.arange(h) - ct)[:, None] / focal_length_px
    norm = np.sqrt(xn ** 2 + yn ** 2 + 1)
    return -xn / norm * np.ones((h, 1)), -yn / norm * np.ones((1, w))


def max_pixel_sine(resolution, focal_length_px, principal_point=None):
    """Largest |direction cosine| along either axis over the image's pixel edges."""
    h, w = resolution
    cs, ct = principal_point if principal_point is not None else ((w - 1) / 2, (h - 1) / 2)
    tx = max(abs(-0.5 - cs), abs(w - 0.5 - cs)) / focal_length_px
    ty = max(abs(-0.5 - ct), abs(h - 0.5 - ct)) / focal_length_px
    t = max(tx, ty)
    return t / math.sqrt(1 + t * t)
