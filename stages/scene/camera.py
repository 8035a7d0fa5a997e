"""The pinhole camera: pixel rays and the projection of world points.

Image conventions (team brief): pixel (t, s) has its centre at integer
(row t, column s); row 0 is the top; column s grows along the camera's
right axis and row t along its down axis.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stages.scene.geometry import _unit, _vec3


@dataclass(frozen=True)
class PinholeCamera:
    """An ideal pinhole camera.

    Parameters
    ----------
    position : (x, y, z)
        Centre of projection, metres.
    look_at : (x, y, z)
        A point on the optical axis.
    up : (x, y, z)
        Approximate up direction; the true up is re-orthogonalised.
    focal_length_px : float
        Focal length in pixels (f_px = f / pixel pitch).
    resolution : (h, w)
        Image height and width in pixels.
    principal_point : (c_s, c_t), optional
        Where the optical axis meets the image, in (column, row) pixel
        coordinates; default the image centre ((w − 1)/2, (h − 1)/2).
        Shifting it is a sensor shift (the light-field cameras use it to put
        the focus plane at zero disparity).

    Notes
    -----
    With forward axis f = normalise(look_at − position), right r = normalise(f × up)
    and up' = r × f, the ray of pixel (t, s) is
    ``d = f + (s − c_s)/f_px · r − (t − c_t)/f_px · up'``: its component along
    f is 1, so a hit at ``position + λ·d`` lies at depth λ along the optical axis.
    """

    position: tuple = (0.0, 0.0, 0.0)
    look_at: tuple = (0.0, 0.0, -1.0)
    up: tuple = (0.0, 1.0, 0.0)
    focal_length_px: float = 100.0
    resolution: tuple = (64, 64)
    principal_point: tuple | None = None

    def __post_init__(self):
        pos = _vec3(self.position, "PinholeCamera.position")
        fwd = _unit(_vec3(self.look_at, "PinholeCamera.look_at") - pos, "PinholeCamera.look_at - position")
        right = np.cross(fwd, _unit(self.up, "PinholeCamera.up"))
        if np.linalg.norm(right) < 1e-9:
            raise ValueError(f"PinholeCamera.up={self.up!r} must not be parallel to the viewing direction")
        right /= np.linalg.norm(right)
        if not self.focal_length_px > 0:
            raise ValueError(f"PinholeCamera.focal_length_px={self.focal_length_px!r} must be > 0 pixels")
        res = tuple(int(n) for n in self.resolution)
        if len(res) != 2 or min(res) < 1:
            raise ValueError(f"PinholeCamera.resolution={self.resolution!r} must be (h, w) >= 1 pixels")
        h, w = res
        pp = ((w - 1) / 2.0, (h - 1) / 2.0) if self.principal_point is None else tuple(
            float(c) for c in self.principal_point)
        object.__setattr__(self, "resolution", res)
        object.__setattr__(self, "principal_point", pp)
        object.__setattr__(self, "_pos", pos)
        object.__setattr__(self, "_basis", np.stack([right, np.cross(right, fwd), fwd]))

    @property
    def basis(self) -> np.ndarray:
        """Rows: right, up, forward unit vectors (world frame)."""
        return self._basis.copy()

    def rays(self, offsets=((0.0, 0.0),)) -> np.ndarray:
        """Ray directions, shape (k, h, w, 3), for sub-pixel ``offsets`` (dt, ds) in pixels.

        Directions have unit component along the optical axis (see Notes of the class).
        """
        h, w = self.resolution
        cs, ct = self.principal_point
        f = float(self.focal_length_px)
        right, up, fwd = self._basis
        out = np.empty((len(offsets), h, w, 3))
        for k, (dt, ds) in enumerate(offsets):
            a = (np.arange(w) + ds - cs) / f
            b = -(np.arange(h) + dt - ct) / f
            out[k] = fwd + a[None, :, None] * right + b[:, None, None] * up
        return out

    def project(self, points) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pixel coordinates (t, s) and depth along the optical axis of world points (N, 3)."""
        rel = np.atleast_2d(np.asarray(points, dtype=np.float64)) - self._pos
        x, y, z = (rel @ self._basis.T).T
        cs, ct = self.principal_point
        f = float(self.focal_length_px)
        with np.errstate(divide="ignore", invalid="ignore"):
            return ct - f * y / z, cs + f * x / z, z


def supersample_offsets(n: int) -> tuple[tuple[float, float], ...]:
    """The n×n sub-pixel offsets (dt, ds) of a box filter over one pixel, pixels."""
    n = int(n)
    if n < 1:
        raise ValueError(f"supersample={n!r} must be an integer >= 1")
    o = (np.arange(n) + 0.5) / n - 0.5
    return tuple((float(a), float(b)) for a in o for b in o)
