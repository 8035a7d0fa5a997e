"""Mesh-based reprojection of ToF depth into another device's view, with a z-buffer.

Thesis Sect. 7.4.2: the ToF pixels are back-projected, joined into the
trivial triangle mesh of the pixel grid (two triangles per 2 x 2 block) and
rendered into the flash unit's (projector's) view; a z-buffer keeps the
nearest surface. The thesis does this on graphics hardware; here a numba
rasteriser does it on the CPU.

Frames: every device uses the OpenCV camera frame (x right, y down, z along
the optical axis); a device's extrinsics (R, t) map reference-frame points
to device points, X_dev = R X_ref + t (see :mod:`stages.acquire.calibration`).
"""

from __future__ import annotations

import functools

import cv2
import numba
import numpy as np


def pixel_rays(K, dist, shape) -> np.ndarray:
    """Normalised ray directions (x/z, y/z) of every pixel centre, undistorted.

    Parameters
    ----------
    K : ndarray, shape (3, 3)
        Camera matrix (pixels).
    dist : ndarray, shape (5,) or None
        OpenCV distortion (k1, k2, p1, p2, k3).
    shape : (h, w)
        Image size in pixels; pixel (t, s) has its centre at (s, t).

    Returns
    -------
    ndarray, float64, shape (h, w, 2)
        A point at depth z on pixel (t, s)'s ray is (x z, y z, z).
    """
    K = np.asarray(K, np.float64)
    d = np.zeros(5) if dist is None else np.asarray(dist, np.float64).ravel()
    return _rays(K.tobytes(), d.tobytes(), (int(shape[0]), int(shape[1]))).copy()


def ray_lengths(K, dist, shape) -> np.ndarray:
    """|(x/z, y/z, 1)| per pixel, float32 (h, w): Euclidean distance = depth * this (read-only, cached)."""
    K = np.asarray(K, np.float64)
    d = np.zeros(5) if dist is None else np.asarray(dist, np.float64).ravel()
    return _lengths(K.tobytes(), d.tobytes(), (int(shape[0]), int(shape[1])))


@functools.lru_cache(maxsize=16)
def _lengths(k_bytes, d_bytes, shape):
    xy = _rays(k_bytes, d_bytes, shape)
    n = np.sqrt(1.0 + (xy**2).sum(-1)).astype(np.float32)
    n.setflags(write=False)
    return n


@functools.lru_cache(maxsize=16)
def _rays(k_bytes, d_bytes, shape):
    K = np.frombuffer(k_bytes).reshape(3, 3)
    d = np.frombuffer(d_bytes)
    h, w = shape
    t, s = np.mgrid[0:h, 0:w].astype(np.float64)
    pts = np.stack([s.ravel(), t.ravel()], -1)[:, None, :]
    if np.any(d):
        xy = cv2.undistortPoints(pts, K, d).reshape(h, w, 2)
    else:
        xy = np.stack([(s - K[0, 2]) / K[0, 0], (t - K[1, 2]) / K[1, 1]], -1)
    xy.setflags(write=False)
    return xy


def backproject(depth, K, dist=None) -> np.ndarray:
    """3-D points (camera frame, m) of a depth map measured along the optical axis.

    Parameters
    ----------
    depth : ndarray, shape (h, w)
        z of each pixel's surface point (m).
    K, dist : see :func:`pixel_rays`.

    Returns
    -------
    ndarray, float32, shape (h, w, 3)
        (x, y, z) with ``project(backproject(depth, K), K) == pixel centres``.
    """
    depth = np.asarray(depth, np.float32)
    if depth.ndim != 2:
        raise ValueError(f"depth must be a 2-D map (h, w), got shape {depth.shape}")
    xy = pixel_rays(K, dist, depth.shape).astype(np.float32)
    return np.concatenate([xy * depth[..., None], depth[..., None]], -1)


def transform(points, R, t) -> np.ndarray:
    """Rigid transform X' = R X + t of points (..., 3)."""
    R = np.asarray(R, np.float32)
    t = np.asarray(t, np.float32).ravel()
    return points @ R.T + t


def project(points, K, dist=None):
    """Pixel coordinates and depth of camera-frame points (OpenCV distortion model).

    Returns
    -------
    u, v, z : ndarray, float32, each of the points' leading shape
        Column, row (pixel centres at integers) and depth z (m). Points with
        z <= 0 get u = v = NaN.
    """
    p = np.asarray(points, np.float32)
    z = p[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        x = np.where(z > 0, p[..., 0] / z, np.nan)
        y = np.where(z > 0, p[..., 1] / z, np.nan)
    if dist is not None and np.any(dist):
        k1, k2, p1, p2, k3 = (float(c) for c in np.asarray(dist, np.float64).ravel()[:5])
        r2 = x * x + y * y
        radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
        x, y = (x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x),
                y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y)
    K = np.asarray(K, np.float32)
    u = K[0, 0] * x + K[0, 1] * y + K[0, 2]
    v = K[1, 1] * y + K[1, 2]
    return u.astype(np.float32), v.astype(np.float32), z.astype(np.float32)


def rasterize_depth(u, v, z, out_shape) -> np.ndarray:
    """Z-buffer render of the grid mesh whose vertex (i, j) lands at pixel (u, v) with depth z.

    Parameters
    ----------
    u, v, z : ndarray, shape (h, w)
        Projected vertex positions (pixels) and depths (m) of a grid mesh; a
        quad's two triangles are (i,j)(i,j+1)(i+1,j) and (i+1,j)(i,j+1)(i+1,j+1).
        Vertices with non-finite values or z <= 0 drop their triangles.
    out_shape : (H, W)
        Size of the output view.

    Returns
    -------
    ndarray, float32, shape (H, W)
        Nearest depth per pixel centre, interpolated perspective-correctly
        (1/z linear in screen space); ``inf`` where no triangle covers it.
    """
    u = np.ascontiguousarray(u, np.float32)
    v = np.ascontiguousarray(v, np.float32)
    z = np.ascontiguousarray(z, np.float32)
    if not (u.shape == v.shape == z.shape) or u.ndim != 2:
        raise ValueError(f"u, v, z must be equal 2-D grids, got {u.shape}, {v.shape}, {z.shape}")
    out = np.full((int(out_shape[0]), int(out_shape[1])), np.inf, np.float32)
    _raster(u, v, z, out)
    return out


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _raster(u, v, z, out):
    h, w = u.shape
    H, W = out.shape
    for i in range(h - 1):
        for j in range(w - 1):
            for tri in range(2):
                if tri == 0:
                    a0, a1, b0, b1, c0, c1 = i, j, i, j + 1, i + 1, j
                else:
                    a0, a1, b0, b1, c0, c1 = i + 1, j, i, j + 1, i + 1, j + 1
                _triangle(u[a0, a1], v[a0, a1], z[a0, a1], u[b0, b1], v[b0, b1], z[b0, b1],
                          u[c0, c1], v[c0, c1], z[c0, c1], out, H, W)


@numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
def _triangle(xa, ya, za, xb, yb, zb, xc, yc, zc, out, H, W):
    if not (za > 0 and zb > 0 and zc > 0):
        return
    if not (np.isfinite(xa) and np.isfinite(xb) and np.isfinite(xc) and np.isfinite(ya)
            and np.isfinite(yb) and np.isfinite(yc)):
        return
    area = (xb - xa) * (yc - ya) - (xc - xa) * (yb - ya)
    if area == 0.0:
        return
    x0 = max(int(np.ceil(min(xa, xb, xc))), 0)
    x1 = min(int(np.floor(max(xa, xb, xc))), W - 1)
    y0 = max(int(np.ceil(min(ya, yb, yc))), 0)
    y1 = min(int(np.floor(max(ya, yb, yc))), H - 1)
    inv = 1.0 / area
    ia, ib, ic = 1.0 / za, 1.0 / zb, 1.0 / zc
    eps = -1e-6
    for py in range(y0, y1 + 1):
        for px in range(x0, x1 + 1):
            wa = ((xb - px) * (yc - py) - (xc - px) * (yb - py)) * inv
            wb = ((xc - px) * (ya - py) - (xa - px) * (yc - py)) * inv
            wc = 1.0 - wa - wb
            if wa >= eps and wb >= eps and wc >= eps:
                depth = 1.0 / (wa * ia + wb * ib + wc * ic)
                if depth < out[py, px]:
                    out[py, px] = depth


def reproject_depth(depth, calib, *, source: str = "tof", target: str = "flash", out_shape=None) -> np.ndarray:
    """Depth map of ``source`` rendered into ``target``'s view through the grid mesh.

    Parameters
    ----------
    depth : ndarray, shape (h, w)
        Depth along ``source``'s optical axis (m), finite and > 0 where valid.
    calib : Calibration
        Devices' intrinsics and extrinsics (:mod:`stages.acquire.calibration`).
    source, target : {"tof", "color", "flash"}
        Device names.
    out_shape : (H, W), optional
        Output size; defaults to ``target``'s resolution. A different size
        scales ``target``'s intrinsics with it (same field of view).

    Returns
    -------
    ndarray, float32, shape (H, W)
        Depth along ``target``'s optical axis (m); ``inf`` where the mesh does
        not cover the pixel.

    Notes
    -----
    Thesis Sect. 7.4.2. The mesh joins every pair of neighbouring pixels, so
    across a depth discontinuity it spans a "rubber sheet" at intermediate
    depths. Those triangles fill the parts of the target's view that the
    source cannot see with depths shallower than the background, which is
    the conservative side of Sect. 7.4.2 (dimmer, never brighter).
    """
    src, dst = calib[source], calib[target]
    K, shape = scaled_intrinsics(dst, out_shape)
    depth = np.ascontiguousarray(depth, np.float32)
    if depth.ndim != 2:
        raise ValueError(f"depth must be a 2-D map (h, w), got shape {depth.shape}")
    R, t = calib.relative(source, target)
    # backproject -> transform -> project in one float32 pass (the same formulas as those functions)
    xy = _rays32(src.K, src.dist, depth.shape)
    d = np.zeros(5) if dst.dist is None else np.asarray(dst.dist, np.float64).ravel()[:5]
    u, v, z = (np.empty(depth.shape, np.float32) for _ in range(3))
    _project_grid(depth, xy, np.asarray(R, np.float32), np.asarray(t, np.float32).ravel(),
                  np.asarray(K, np.float32), d.astype(np.float32), bool(np.any(d)), u, v, z)
    out = np.full((int(shape[0]), int(shape[1])), np.inf, np.float32)
    _raster(u, v, z, out)
    return out


def _rays32(K, dist, shape):
    K = np.asarray(K, np.float64)
    d = np.zeros(5) if dist is None else np.asarray(dist, np.float64).ravel()
    return _rays32_cached(K.tobytes(), d.tobytes(), (int(shape[0]), int(shape[1])))


@functools.lru_cache(maxsize=16)
def _rays32_cached(k_bytes, d_bytes, shape):
    xy = np.ascontiguousarray(_rays(k_bytes, d_bytes, shape), np.float32)
    xy.setflags(write=False)
    return xy


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _project_grid(depth, xy, R, t, K, dist, distorted, u, v, z):
    h, w = depth.shape
    k1, k2, p1, p2, k3 = dist[0], dist[1], dist[2], dist[3], dist[4]
    nan = np.float32(np.nan)
    for i in range(h):
        for j in range(w):
            zs = depth[i, j]
            px, py = xy[i, j, 0] * zs, xy[i, j, 1] * zs
            X = R[0, 0] * px + R[0, 1] * py + R[0, 2] * zs + t[0]
            Y = R[1, 0] * px + R[1, 1] * py + R[1, 2] * zs + t[1]
            Z = R[2, 0] * px + R[2, 1] * py + R[2, 2] * zs + t[2]
            z[i, j] = Z
            if Z > 0:
                x, y = X / Z, Y / Z
            else:
                x, y = nan, nan
            if distorted:
                r2 = x * x + y * y
                radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
                x, y = (x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x),
                        y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y)
            u[i, j] = K[0, 0] * x + K[0, 1] * y + K[0, 2]
            v[i, j] = K[1, 1] * y + K[1, 2]


def scaled_intrinsics(device, out_shape=None):
    """A device's camera matrix scaled to ``out_shape`` (same field of view) and that shape."""
    h, w = device.resolution
    if out_shape is None or tuple(out_shape) == (h, w):
        return np.asarray(device.K, np.float64), (h, w)
    H, W = (int(n) for n in out_shape)
    if H <= 0 or W <= 0:
        raise ValueError(f"out_shape = {out_shape!r} must be two positive pixel counts (H, W)")
    sx, sy = W / w, H / h
    K = np.asarray(device.K, np.float64).copy()
    K[0, 0] *= sx
    K[0, 1] *= sx
    K[0, 2] = (K[0, 2] + 0.5) * sx - 0.5
    K[1, 1] *= sy
    K[1, 2] = (K[1, 2] + 0.5) * sy - 0.5
    return K, (H, W)
