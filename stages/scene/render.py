"""The scene and its vectorised ray caster: nearest hit over all primitives, shading, images.

``render(scene, camera)`` gives a shaded image together with exact geometry
(depth along the optical axis, world position, normal, albedo) per pixel.
Planes, spheres, point and directional lights go through the compiled
kernels of :mod:`stages.scene.raycast`; meshes (and any other primitive with
``intersect``/``surface`` methods) through their numpy methods.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from stages.scene import raycast
from stages.scene.camera import PinholeCamera, supersample_offsets
from stages.scene.geometry import Plane, Sphere
from stages.scene.lights import shade
from stages.scene.materials import _rgb

#: Shadow rays start this far (metres) off the surface along its normal.
SHADOW_BIAS = 1e-6


@dataclass(frozen=True, eq=False)
class Scene:
    """Primitives, lights and ambient light.

    Parameters
    ----------
    objects : sequence of Plane / Sphere / Mesh
    lights : sequence of PointLight / DirectionalLight
    ambient : RGB
        Ambient irradiance (renderer units, see :mod:`stages.scene.lights`).
    background : RGB
        Radiance of rays that hit nothing.
    shadows : bool
        Cast shadow rays to every light (one extra cast per light).
    name : str
    hints : dict
        Recommended viewing set-up of a named scene (see
        :func:`stages.scene.lightfield.default_setup`): ``fov`` (horizontal
        field of view, rad), ``focus_distance`` (m), ``depth_range``
        ([near, far] metres of visible geometry) and ``max_disparity``
        (target largest |disparity|, pixels per view step).
    """

    objects: tuple = ()
    lights: tuple = ()
    ambient: object = 0.0
    background: object = 0.0
    shadows: bool = False
    name: str = ""
    hints: dict = field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "objects", tuple(self.objects))
        object.__setattr__(self, "lights", tuple(self.lights))
        object.__setattr__(self, "ambient", _rgb(self.ambient, "Scene.ambient"))
        object.__setattr__(self, "background", _rgb(self.background, "Scene.background"))
        if not self.objects:
            raise ValueError("Scene.objects is empty; add at least one Plane, Sphere or Mesh")
        object.__setattr__(self, "_packed", raycast.pack(self.objects))
        object.__setattr__(self, "_others", tuple(
            k for k, o in enumerate(self.objects) if not isinstance(o, (Plane, Sphere))))
        lights = raycast.pack_lights(self.lights)
        # The compiled shader handles point/directional lights and plane/sphere occluders.
        compiled = lights is not None and not (self.shadows and self._others)
        object.__setattr__(self, "_lights", lights if compiled else None)


@dataclass
class RenderResult:
    """One rendered image with its exact per-pixel geometry (pixel centres).

    Attributes
    ----------
    rgb : ndarray (h, w, 3) float32
        Linear radiance clipped to [0, 1] (box-filtered when supersampled).
    depth : ndarray (h, w) float32
        Distance along the optical axis, metres; ``inf`` where nothing is hit.
    position, normal, albedo : ndarray (h, w, 3) float32
        World hit point (metres; NaN on a miss), unit normal facing the camera,
        surface albedo.
    hit : ndarray (h, w) bool
    specular : ndarray (h, w, 3) float32
        The Phong part of ``rgb`` before clipping (a highlight mask: > 0).
    primitive : ndarray (h, w) int32
        Index into ``scene.objects`` of the surface seen, −1 on a miss.
    """

    rgb: np.ndarray
    depth: np.ndarray
    position: np.ndarray
    normal: np.ndarray
    albedo: np.ndarray
    hit: np.ndarray
    specular: np.ndarray
    primitive: np.ndarray


def intersect(scene: Scene, origins, dirs):
    """Nearest hit over all primitives.

    Parameters
    ----------
    origins : array (3,) or (N, 3)
    dirs : array (N, 3)
        Rays ``origins + t·dirs`` (not necessarily unit).

    Returns
    -------
    t : ndarray (N,)
        Ray parameter of the nearest hit (``inf`` on a miss).
    index : ndarray (N,) int
        Index of the primitive hit, −1 on a miss.
    aux : ndarray (N, 3) or None
        Per-hit data of mesh hits (see :mod:`stages.scene.geometry`).
    """
    dirs = np.ascontiguousarray(dirs, dtype=np.float64)
    origins = np.ascontiguousarray(np.atleast_2d(origins), dtype=np.float64)
    n = len(dirs)
    t_best = np.empty(n)
    index = np.empty(n, dtype=np.int64)
    raycast.nearest(origins, dirs, *scene._packed, t_best, index)
    aux_best = None
    for k in scene._others:
        t, aux = scene.objects[k].intersect(origins[0] if len(origins) == 1 else origins, dirs)
        nearer = t < t_best
        t_best = np.where(nearer, t, t_best)
        index[nearer] = k
        if aux is not None:
            if aux_best is None:
                aux_best = np.zeros((n, 3))
            aux_best[nearer] = aux[nearer]
    return t_best, index, aux_best


def _occluded(scene: Scene, skip: int):
    """Shadow test: is anything between each point and its light? (any hit, nearest not needed).

    Primitive ``skip`` is left out when it is convex (a plane or sphere cannot
    shadow its own lit side).
    """
    skip_convex = skip if getattr(scene.objects[skip], "convex", False) else -1

    def test(points, to_light, dist):
        points = np.ascontiguousarray(points, dtype=np.float64)
        to_light = np.ascontiguousarray(to_light, dtype=np.float64)
        occ = np.empty(len(points), dtype=np.bool_)
        raycast.any_hit(points, to_light, np.ascontiguousarray(dist, dtype=np.float64), *scene._packed,
                        skip_convex, occ)
        for k in scene._others:
            active = np.flatnonzero(~occ)
            if active.size == 0:
                break
            t, _ = scene.objects[k].intersect(points[active], to_light[active])
            occ[active[t < dist[active]]] = True
        return occ
    return test


def _shade(scene: Scene, k: int, points, normals, to_viewer, albedo):
    """Diffuse and specular radiance of points on object ``k`` (see :func:`stages.scene.lights.shade`)."""
    mat = scene.objects[k].material
    if scene._lights is None:
        return shade(points, normals, to_viewer, albedo, mat, scene.lights, scene.ambient,
                     _occluded(scene, k) if scene.shadows else None)
    diffuse, specular = np.empty_like(points), np.empty_like(points)
    skip = k if getattr(scene.objects[k], "convex", False) else -1
    raycast.shade_points(points, np.ascontiguousarray(normals), np.ascontiguousarray(to_viewer),
                         np.ascontiguousarray(albedo, dtype=np.float64), np.asarray(mat.specular),
                         float(mat.shininess), scene._lights, np.asarray(scene.ambient), bool(scene.shadows),
                         *scene._packed, skip, diffuse, specular)
    return diffuse, specular


def trace(scene: Scene, origin, dirs, *, shading=True) -> dict:
    """Cast rays ``origin + t·dirs`` (origin (3,), dirs (N, 3)) and shade the hits.

    Returns a dict of flat arrays: ``t``, ``index``, ``position``, ``normal``,
    ``albedo`` and, when ``shading``, ``diffuse`` and ``specular``.
    """
    origin = np.asarray(origin, dtype=np.float64)
    t, index, aux = intersect(scene, origin, dirs)
    n = len(dirs)
    out = {"t": t, "index": index,
           "position": np.full((n, 3), np.nan), "normal": np.zeros((n, 3)), "albedo": np.zeros((n, 3))}
    if shading:
        out["diffuse"] = np.broadcast_to(np.asarray(scene.background), (n, 3)).copy()
        out["specular"] = np.zeros((n, 3))
    for k, obj in enumerate(scene.objects):
        idx = np.flatnonzero(index == k)
        if idx.size == 0:
            continue
        d = dirs[idx]
        p = origin + t[idx, None] * d
        normal, uv = obj.surface(p, None if aux is None else aux[idx])
        # Two-sided surfaces: the normal faces the incoming ray.
        normal = np.where((np.einsum("ij,ij->i", normal, d) > 0)[:, None], -normal, normal)
        albedo = obj.material.albedo(uv)
        out["position"][idx] = p
        out["normal"][idx] = normal
        out["albedo"][idx] = albedo
        if shading:
            to_viewer = -d / np.linalg.norm(d, axis=-1, keepdims=True)
            biased = p + SHADOW_BIAS * normal
            diffuse, specular = _shade(scene, k, biased, normal, to_viewer, albedo)
            out["diffuse"][idx] = diffuse
            out["specular"][idx] = specular
    return out


def render(scene: Scene, camera: PinholeCamera, *, supersample: int = 1) -> RenderResult:
    """Ray-cast ``scene`` through ``camera``.

    Parameters
    ----------
    scene : Scene
    camera : PinholeCamera
    supersample : int
        ``rgb`` (and ``specular``) is the mean over supersample × supersample
        sub-pixel rays (box-filter anti-aliasing of edges and textures); the
        geometry (depth, position, normal, albedo, hit) is always that of the
        pixel-centre ray, so it is exact at integer pixel coordinates.

    Returns
    -------
    RenderResult
        ``depth[t, s]`` is the distance along the optical axis: a point P seen
        at (t, s) satisfies ``camera.project(P) == (t, s, depth[t, s])``.
    """
    h, w = camera.resolution
    offsets = supersample_offsets(supersample)
    centre = trace(scene, camera.position, camera.rays().reshape(-1, 3), shading=supersample == 1)
    if supersample == 1:
        colour, spec = centre["diffuse"] + centre["specular"], centre["specular"]
    else:
        sub = trace(scene, camera.position, camera.rays(offsets).reshape(-1, 3))
        k = len(offsets)
        spec = sub["specular"].reshape(k, h * w, 3).mean(axis=0)
        colour = sub["diffuse"].reshape(k, h * w, 3).mean(axis=0) + spec
    hit = centre["index"] >= 0
    depth = np.where(hit, centre["t"], np.inf)

    def img(a, c=3):
        return a.reshape(h, w, c).astype(np.float32) if c > 1 else a.reshape(h, w).astype(np.float32)

    return RenderResult(
        rgb=np.clip(img(colour), 0.0, 1.0), depth=img(depth, 1), position=img(centre["position"]),
        normal=img(centre["normal"]), albedo=img(centre["albedo"]), hit=hit.reshape(h, w),
        specular=img(spec), primitive=centre["index"].reshape(h, w).astype(np.int32))
