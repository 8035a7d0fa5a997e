"""Synthetic calibration targets: exact ray-cast images of printed and projected checkerboards (Sect. 7.3.2).

Test and benchmark images for :mod:`stages.acquire.calibration`:
:func:`render_plane` casts one ray per sub-pixel through an OpenCV pinhole
camera (K, distortion) onto a textured plane with pose (R, t),
X_cam = R X_plane + t, and box-filters the result;
:func:`render_checkerboard` textures it with a printed checkerboard and
:func:`render_split_checkerboard` with the colour-split target of the flash
unit's projector calibration.
"""

from __future__ import annotations

import cv2
import numpy as np

from stages.acquire.calibration import DeviceCalibration, projector_corners
from stages.acquire.reproject import project


def checker(x, y, pattern_size, square, origin=(0.0, 0.0)):
    """1 on the dark squares of a checkerboard whose first inner corner is at ``origin``, else 0.

    The board has (nx + 1) x (ny + 1) squares, dark at its four corners; outside it is light.
    """
    nx, ny = pattern_size
    a = np.floor((np.asarray(x) - origin[0]) / square) + 1
    b = np.floor((np.asarray(y) - origin[1]) / square) + 1
    inside = (a >= 0) & (a <= nx) & (b >= 0) & (b <= ny)
    return (inside & ((a + b) % 2 == 0)).astype(np.float32)


def render_plane(K, dist, R, t, resolution, texture, *, supersample: int = 4) -> np.ndarray:
    """Image of a textured plane (z = 0 of its own frame) by exact ray casting, box-filtered.

    Parameters
    ----------
    K, dist : camera matrix and distortion of the viewing camera.
    R, t : pose of the plane, X_cam = R X_plane + t.
    resolution : (h, w).
    texture : callable ``texture(xy, X_cam) -> (N, C)``
        Colour of plane points given their plane coordinates (N, 2) and camera-frame positions (N, 3).
    supersample : int
        Rays per pixel along each axis (anti-aliasing by a box filter over the pixel).

    Returns
    -------
    ndarray, float32, shape (h, w, C)
        0 where a ray misses the plane (parallel or behind the camera).
    """
    h, w = resolution
    n = int(supersample)
    off = (np.arange(n) + 0.5) / n - 0.5
    t_, s_ = np.mgrid[0:h, 0:w].astype(np.float64)
    ss = np.broadcast_to(s_[:, :, None, None] + off[None, None, None, :], (h, w, n, n)).ravel()
    tt = np.broadcast_to(t_[:, :, None, None] + off[None, None, :, None], (h, w, n, n)).ravel()
    K = np.asarray(K, np.float64)
    if dist is not None and np.any(dist):
        xy = cv2.undistortPoints(np.stack([ss, tt], -1)[:, None, :], K, np.asarray(dist, np.float64)).reshape(-1, 2)
    else:
        xy = np.stack([(ss - K[0, 2]) / K[0, 0], (tt - K[1, 2]) / K[1, 1]], -1)
    d = np.concatenate([xy, np.ones((len(xy), 1))], 1)
    R = np.asarray(R, np.float64)
    t = np.asarray(t, np.float64).ravel()
    normal = R[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = (normal @ t) / (d @ normal)
    hit = np.isfinite(lam) & (lam > 0)
    X = d * np.where(hit, lam, 0.0)[:, None]
    plane = (X - t) @ R
    col = np.asarray(texture(plane[:, :2], X), np.float32)
    col = col.reshape(len(X), -1) * hit[:, None]
    return col.reshape(h, w, n * n, -1).mean(2)


def render_checkerboard(K, R, t, resolution, *, pattern_size=(9, 6), square_size=0.025, dist=None,
                        supersample: int = 4, dark: float = 0.05, light: float = 0.95) -> np.ndarray:
    """Grey image (h, w) of a printed checkerboard with pose (R, t), for calibration tests."""
    def tex(xy, X):
        return light + (dark - light) * checker(xy[:, 0], xy[:, 1], pattern_size, square_size)
    return render_plane(K, dist, R, t, resolution, tex, supersample=supersample)[..., 0]


def render_split_checkerboard(K, R, t, resolution, projector: DeviceCalibration, *, pattern_size=(9, 6),
                              square_size=0.025, projector_pattern_size=(8, 5), projector_square_px=100.0,
                              dist=None, supersample: int = 4, ambient: float = 0.3, flash: float = 0.6):
    """Colour image (h, w, 3) of the colour-split calibration target of Sect. 7.3.2.

    The board is printed in blue ink (reflectance (0.08, 0.15, 0.88), paper 0.9);
    the projector (``projector``: K, dist and pose relative to this camera)
    projects a red-and-white checkerboard: red light everywhere in its frame,
    blue light on the white squares only. Under white ambient light the red
    channel then shows the printed pattern (the ink absorbs red, the red
    light is uniform) and the blue channel the projected one (ink and paper
    reflect blue alike, to 2 %).
    """
    ink, paper = np.array([0.08, 0.15, 0.88]), np.array([0.9, 0.9, 0.9])
    corners = projector_corners(projector_pattern_size, projector_square_px, projector.resolution)
    ph, pw = projector.resolution

    def tex(xy, X):
        rho = paper + (ink - paper) * checker(xy[:, 0], xy[:, 1], pattern_size, square_size)[:, None]
        Xp = X @ projector.R.T + projector.t
        u, v, z = project(Xp, projector.K, projector.dist)
        lit = (z > 0) & (u >= -0.5) & (u < pw - 0.5) & (v >= -0.5) & (v < ph - 0.5)
        white = 1.0 - checker(u, v, projector_pattern_size, projector_square_px, tuple(corners[0]))
        light = flash * np.stack([lit, np.zeros_like(white), lit * white], -1)
        return rho * (ambient + light)
    return render_plane(K, dist, R, t, resolution, tex, supersample=supersample)
