"""Light fields of a scene: a grid of sensor-shifted parallel pinhole cameras with exact disparity.

Camera grid (team brief): view (v, u) of an nv × nu grid sits at
x = (u − uc)·b, y = −(v − vc)·b, z = 0 with uc = (nu − 1)/2, vc = (nv − 1)/2,
looks along −z with up +y, and its sensor is shifted so that the focus plane
Z = Z_f has zero disparity. A point at depth Z then has disparity (pixels per
view step, positive nearer than Z_f)

    d = f_px·b·(1/Z − 1/Z_f),

and a point at centre-view pixel (t_c, s_c) appears in view (v, u) at
s = s_c + d·(uc − u), t = t_c + d·(vc − v).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stages.scene.camera import PinholeCamera
from stages.scene.render import Scene, intersect, render

#: Horizontal field of view used when a scene gives no hint: tan(fov/2) = 0.45 (about 48.5 deg).
DEFAULT_FOV = 2.0 * math.atan(0.45)


@dataclass
class LightFieldRender:
    """A rendered light field with exact ground truth.

    Attributes
    ----------
    lightfield : ndarray (nv, nu, h, w, 3) float32
        LF[v, u, t, s, c], linear RGB in [0, 1].
    disparity : ndarray (nv, nu, h, w) float32
        Exact disparity of the surface seen at each pixel centre, pixels per
        view step (HCI sign); −f_px·b/Z_f where nothing is hit.
    depth : ndarray (nv, nu, h, w) float32
        Depth Z along the optical axis, metres (``inf`` where nothing is hit).
    attrs : dict
        The light-field node attrs of the brief (SI units) plus ``scene`` and
        ``supersample``.
    specular : ndarray (nv, nu, h, w) float32
        Mean over channels of the Phong part of the radiance (> 0 inside highlights).
    """

    lightfield: np.ndarray
    disparity: np.ndarray
    depth: np.ndarray
    attrs: dict
    specular: np.ndarray


def _check_setup(grid, baseline, focal_length_px, resolution, focus_distance):
    grid = tuple(int(n) for n in grid)
    if len(grid) != 2 or min(grid) < 1:
        raise ValueError(f"grid={grid!r} must be (nv, nu) >= 1 views")
    resolution = tuple(int(n) for n in resolution)
    if len(resolution) != 2 or min(resolution) < 1:
        raise ValueError(f"resolution={resolution!r} must be (h, w) >= 1 pixels")
    if not baseline > 0:
        raise ValueError(f"baseline={baseline!r} must be > 0 metres (camera spacing)")
    if not focal_length_px > 0:
        raise ValueError(f"focal_length_px={focal_length_px!r} must be > 0 pixels")
    if not focus_distance > 0:
        raise ValueError(f"focus_distance={focus_distance!r} must be > 0 metres (depth of zero disparity)")
    return grid, float(baseline), float(focal_length_px), resolution, float(focus_distance)


def view_camera(v, u, *, grid, baseline, focal_length_px, resolution, focus_distance) -> PinholeCamera:
    """The pinhole camera of view (v, u), sensor-shifted to focus at ``focus_distance``.

    Notes
    -----
    The principal point moves by f_px·x_u/Z_f in s and by −f_px·y_v/Z_f in t
    (x_u, y_v the camera position), so points at Z_f project to the same pixel
    in every view (thesis Sect. 6.1.1: the two-plane parametrisation with the
    focal plane as the (s, t) plane).
    """
    (nv, nu), b, f, (h, w), zf = _check_setup(grid, baseline, focal_length_px, resolution, focus_distance)
    x = (u - (nu - 1) / 2.0) * b
    y = -(v - (nv - 1) / 2.0) * b
    pp = ((w - 1) / 2.0 + f * x / zf, (h - 1) / 2.0 - f * y / zf)
    return PinholeCamera(position=(x, y, 0.0), look_at=(x, y, -1.0), up=(0.0, 1.0, 0.0),
                         focal_length_px=f, resolution=(h, w), principal_point=pp)


def depth_to_disparity(depth, *, baseline, focal_length_px, focus_distance):
    """d = f_px·b·(1/Z − 1/Z_f), pixels per view step (Z = inf gives −f_px·b/Z_f)."""
    with np.errstate(divide="ignore"):
        return focal_length_px * baseline * (1.0 / np.asarray(depth, dtype=np.float64) - 1.0 / focus_distance)


def default_setup(scene: Scene, resolution, *, baseline=None, focal_length_px=None, focus_distance=None):
    """Fill unset camera parameters from a named scene's ``hints``.

    ``focal_length_px`` defaults to (w/2)/tan(fov/2), ``focus_distance`` to the
    hint, and ``baseline`` to the spacing at which the largest |disparity|
    over the hinted ``depth_range`` equals ``max_disparity`` pixels per view
    step (so disparities stay HCI-like, about ±2 px, at any resolution).

    Returns
    -------
    baseline, focal_length_px, focus_distance : float
        Metres, pixels, metres.
    """
    hints = scene.hints
    h, w = (int(n) for n in resolution)
    if focal_length_px is None:
        focal_length_px = 0.5 * w / math.tan(0.5 * hints.get("fov", DEFAULT_FOV))
    if focus_distance is None:
        if "focus_distance" not in hints:
            raise ValueError(f"scene {scene.name!r} has no focus_distance hint: pass focus_distance (metres)")
        focus_distance = hints["focus_distance"]
    if baseline is None:
        if "depth_range" not in hints:
            raise ValueError(f"scene {scene.name!r} has no depth_range hint: pass baseline (metres)")
        near, far = hints["depth_range"]
        span = max(abs(1.0 / near - 1.0 / focus_distance), abs(1.0 / far - 1.0 / focus_distance))
        baseline = hints.get("max_disparity", 2.0) / (focal_length_px * span)
    return float(baseline), float(focal_length_px), float(focus_distance)


def lightfield_depth(scene: Scene, *, grid, baseline, focal_length_px, resolution, focus_distance):
    """Depth Z[v, u, t, s] (metres, ``inf`` on a miss) of every view's pixel centres, geometry only.

    Cheaper than :func:`render_lightfield` (no shading or textures): used to
    find a light field's exact disparity range before rendering it.
    """
    grid, b, f, res, zf = _check_setup(grid, baseline, focal_length_px, resolution, focus_distance)
    out = np.empty(grid + res, dtype=np.float32)
    for v, u in np.ndindex(*grid):
        cam = view_camera(v, u, grid=grid, baseline=b, focal_length_px=f, resolution=res, focus_distance=zf)
        t, _, _ = intersect(scene, np.asarray(cam.position), cam.rays().reshape(-1, 3))
        out[v, u] = t.reshape(res)
    return out


def lightfield_attrs(*, grid, baseline, focal_length_px, resolution, focus_distance, disparity_range,
                     channels=3, **extra) -> dict:
    """The light-field node attrs of the team brief (SI units, JSON types)."""
    attrs = {"grid": [int(n) for n in grid], "resolution": [int(n) for n in resolution],
             "baseline": float(baseline), "focal_length_px": float(focal_length_px),
             "focus_distance": float(focus_distance),
             "disparity_range": [float(disparity_range[0]), float(disparity_range[1])],
             "channels": int(channels)}
    attrs.update(extra)
    return attrs


def render_lightfield(scene: Scene, *, grid, baseline, focal_length_px, resolution, focus_distance,
                      supersample=1) -> LightFieldRender:
    """Render LF[v, u, t, s, c] of ``scene`` from a grid of sensor-shifted parallel cameras.

    Parameters
    ----------
    scene : Scene
    grid : (nv, nu)
        Number of view rows and columns.
    baseline : float
        Spacing b of neighbouring cameras, metres.
    focal_length_px : float
        Focal length f_px, pixels.
    resolution : (h, w)
        Pixels per view.
    focus_distance : float
        Depth Z_f of the zero-disparity plane, metres.
    supersample : int
        Sub-pixel rays per pixel and axis for the colours (see :func:`render`).

    Returns
    -------
    LightFieldRender
        ``disparity == f_px·b·(1/depth − 1/Z_f)`` exactly (to float32), with
        ``attrs["disparity_range"]`` its minimum and maximum.

    Notes
    -----
    Thesis Sect. 6.1.1 (light-field parametrisation) and the HCI 4D light
    field benchmark conventions (doi:10.1007/978-3-319-54187-7_2).
    """
    grid, b, f, res, zf = _check_setup(grid, baseline, focal_length_px, resolution, focus_distance)
    lf = np.empty(grid + res + (3,), dtype=np.float32)
    depth = np.empty(grid + res, dtype=np.float32)
    spec = np.empty(grid + res, dtype=np.float32)
    for v, u in np.ndindex(*grid):
        cam = view_camera(v, u, grid=grid, baseline=b, focal_length_px=f, resolution=res, focus_distance=zf)
        r = render(scene, cam, supersample=supersample)
        lf[v, u], depth[v, u], spec[v, u] = r.rgb, r.depth, r.specular.mean(axis=-1)
    disparity = depth_to_disparity(depth, baseline=b, focal_length_px=f, focus_distance=zf).astype(np.float32)
    attrs = lightfield_attrs(grid=grid, baseline=b, focal_length_px=f, resolution=res, focus_distance=zf,
                             disparity_range=(disparity.min(), disparity.max()), scene=scene.name,
                             supersample=int(supersample))
    return LightFieldRender(lf, disparity, depth, attrs, spec)
