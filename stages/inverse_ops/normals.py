"""Normals from a depth buffer and a local lighting model (thesis Sect. 5.3.1).

Points P_i = M_p^-1 d_i are back-projected from the depth buffer; normals come either from
the cross product n0 = (P1 - P0) x (P2 - P0) of two neighbours (fast, noise-sensitive) or
from a least-squares tangent plane z - z0 = a (x - x0) + b (y - y0) through 5, 9 or 13
neighbouring points, n0 = (a, b, -1) (Eq. 5.4). Every normal is turned to face the camera.
"""

from __future__ import annotations

import numpy as np

#: Pixel offsets (dt, ds) of the plane-fit neighbourhoods (centre included).
NEIGHBOURHOODS = {
    5: [(0, 0), (-1, 0), (1, 0), (0, -1), (0, 1)],
    9: [(dt, ds) for dt in (-1, 0, 1) for ds in (-1, 0, 1)],
    13: [(dt, ds) for dt in (-1, 0, 1) for ds in (-1, 0, 1)] + [(-2, 0), (2, 0), (0, -2), (0, 2)],
}
METHODS = ("cross", "plane5", "plane9", "plane13")


def back_project(depth, *, focal_length_px, position=(0.0, 0.0), look_at=None, focus_distance=1.0):
    """World points (h, w, 3) of a depth buffer (depth along the optical axis, metres).

    The camera sits at (x_c, y_c, 0) looking along -z; pixel (t, s) looks at the
    focus-plane point X_f = look_x + Z_f (s - (w-1)/2) / f_px, Y_f = look_y - Z_f (t - (h-1)/2) / f_px
    (``look_at`` None: straight ahead), so P = C + Z ((X_f - x_c)/Z_f, (Y_f - y_c)/Z_f, -1).
    Non-finite depth gives NaN points.
    """
    h, w = depth.shape
    xc, yc = position
    lx, ly = (xc, yc) if look_at is None or len(look_at) == 0 else look_at
    s = np.arange(w)[None, :]
    t = np.arange(h)[:, None]
    tx = (lx - xc) / focus_distance + (s - (w - 1) / 2) / focal_length_px
    ty = (ly - yc) / focus_distance - (t - (h - 1) / 2) / focal_length_px
    z = np.where(np.isfinite(depth), depth, np.nan).astype(np.float64)
    return np.stack([xc + z * tx, yc + z * ty, -z], axis=-1)


def _shift(a, dt, ds):
    """a[t + dt, s + ds] with NaN beyond the border."""
    out = np.full_like(a, np.nan)
    h, w = a.shape[:2]
    src = (slice(max(dt, 0), h + min(dt, 0)), slice(max(ds, 0), w + min(ds, 0)))
    dst = (slice(max(-dt, 0), h + min(-dt, 0)), slice(max(-ds, 0), w + min(-ds, 0)))
    out[dst] = a[src]
    return out


def _face_camera(n, points, camera):
    n = n / np.linalg.norm(n, axis=-1, keepdims=True)
    flip = np.einsum("...i,...i->...", n, np.asarray(camera) - points) < 0
    return np.where(flip[..., None], -n, n)


def normals_cross(points, camera=(0.0, 0.0, 0.0)):
    """n0 = (P_down - P0) x (P_right - P0), backward neighbours on the last row/column."""
    down = _shift(points, 1, 0)
    right = _shift(points, 0, 1)
    down = np.where(np.isnan(down), 2 * points - _shift(points, -1, 0), down)
    right = np.where(np.isnan(right), 2 * points - _shift(points, 0, -1), right)
    n = np.cross(down - points, right - points)
    return _face_camera(n, points, camera)


def normals_plane_fit(points, neighbours=9, camera=(0.0, 0.0, 0.0)):
    """Tangent-plane normals by least squares over 5, 9 or 13 neighbours (Eq. 5.4).

    Minimises sum_i (dz_i - a dx_i - b dy_i)^2 with d* = P_i - P0 over the valid neighbours;
    pixels with fewer than three valid points, or a degenerate fit, get NaN.
    """
    if neighbours not in NEIGHBOURHOODS:
        raise ValueError(f"neighbours={neighbours!r} must be one of {sorted(NEIGHBOURHOODS)}")
    sxx = sxy = syy = sxz = syz = 0.0
    count = 0
    for dt, ds in NEIGHBOURHOODS[neighbours]:
        d = _shift(points, dt, ds) - points
        ok = np.all(np.isfinite(d), axis=-1)
        dx, dy, dz = (np.where(ok, d[..., i], 0.0) for i in range(3))
        sxx, sxy, syy = sxx + dx * dx, sxy + dx * dy, syy + dy * dy
        sxz, syz = sxz + dx * dz, syz + dy * dz
        count = count + ok
    det = sxx * syy - sxy * sxy
    with np.errstate(divide="ignore", invalid="ignore"):
        a = (sxz * syy - syz * sxy) / det
        b = (syz * sxx - sxz * sxy) / det
    good = (count >= 3) & (np.abs(det) > 1e-30)
    n = np.stack([a, b, -np.ones_like(a)], axis=-1)
    n[~good] = np.nan
    return _face_camera(n, points, camera)


def estimate_normals(points, method="plane9", camera=(0.0, 0.0, 0.0)):
    """Normals (h, w, 3) by ``method`` in {"cross", "plane5", "plane9", "plane13"}."""
    if method == "cross":
        return normals_cross(points, camera)
    if method in METHODS:
        return normals_plane_fit(points, int(method[5:]), camera)
    raise ValueError(f"normals={method!r} must be one of {METHODS}")


def shade(albedo, points, normals, *, camera, lights, ambient=(0.1, 0.1, 0.1), specular=0.0, shininess=32.0):
    """Local lighting: albedo (ambient + sum diffuse) + specular highlights (Blinn-Phong).

    Parameters
    ----------
    albedo : ndarray (h, w, 3)
        Reflectance; the thesis uses the rendered colour buffer.
    lights : sequence of dict
        ``{"type": "point", "position": (x, y, z), "color": (r, g, b)}`` or
        ``{"type": "directional", "direction": (dx, dy, dz), "color": ...}`` with ``direction``
        the way the light travels. No distance fall-off (the constant attenuation of a
        real-time shader).
    Pixels without a normal (NaN) get the ambient term only.
    """
    n = np.nan_to_num(normals)
    view = np.asarray(camera, np.float64) - points
    view /= np.linalg.norm(view, axis=-1, keepdims=True)
    diffuse = np.zeros_like(albedo, dtype=np.float64)
    highlight = np.zeros_like(diffuse)
    for light in lights:
        color = np.asarray(light.get("color", (1.0, 1.0, 1.0)), np.float64)
        if light["type"] == "point":
            to_light = np.asarray(light["position"], np.float64) - points
        elif light["type"] == "directional":
            to_light = -np.broadcast_to(np.asarray(light["direction"], np.float64), points.shape)
        else:
            raise ValueError(f"light type {light['type']!r} must be 'point' or 'directional'")
        to_light = to_light / np.linalg.norm(to_light, axis=-1, keepdims=True)
        cos = np.clip(np.einsum("...i,...i->...", n, to_light), 0, None)
        diffuse += np.nan_to_num(cos)[..., None] * color
        if specular:
            half = to_light + view
            half /= np.linalg.norm(half, axis=-1, keepdims=True)
            spec = np.clip(np.einsum("...i,...i->...", n, half), 0, None) ** shininess * (cos > 0)
            highlight += np.nan_to_num(spec)[..., None] * color * specular
    return (albedo * (np.asarray(ambient, np.float64) + diffuse) + highlight).astype(np.float32)
